"""quadswarm: simulation and robust formation control of quadcopter swarms."""

__version__ = "0.1.0"
