"""The ``quadswarm`` command's first lines, before the package is imported.

Importing quadswarm (numpy, scipy, pandas, xarray, numba) takes seconds; a Ctrl-C or SIGTERM
meanwhile ended the command with a traceback of the import (or silently). Here they end it with
one line and the usual status (130, 143) until the command line installs its own handlers.
When the command is done, they are ignored: what is left is exiting, and a signal then would
turn a finished, written run into a status of 130 or 143.
"""

import os
import signal
import sys

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _while_starting(signum: int, _frame: object) -> None:
    sys.stderr.write(f"quadswarm: interrupted: {signal.Signals(signum).name} while starting\n")
    os._exit(128 + signum)


def main() -> None:
    """Console entry point: :func:`quadswarm.cli.main` with the signals handled around it."""
    for signum in _SIGNALS:
        signal.signal(signum, _while_starting)
    from quadswarm.cli import main as command

    status = command()
    for signum in _SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    sys.exit(status)
