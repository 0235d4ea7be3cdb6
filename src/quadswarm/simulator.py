"""The closed-loop simulation: fixed-step RK4 plant, sampled-and-held controller, exit status.

The whole time loop (:func:`run_loop`) is one compiled function on float arrays: plant
(eq 11), mixer (eq 10), disturbances (eqs 62, 64), controller and recording, with the state
stacked over agents. :func:`simulate` prepares the arrays from a :class:`SimulationSetup`,
runs the loop, and assembles the dataset of ``docs/timeseries.md``.

Timing: the plant advances with classical RK4 at ``dt_s``; the controller is evaluated every
``control_period_s`` (a multiple of ``dt_s``) and its output held in between (zero-order
hold); the record is taken every ``record_period_s`` (a multiple of ``dt_s``).

Exit status: the run stops at the first step after which some agent has a non-finite state
(``nan``), a tilt beyond ``tilt_limit`` (``tilt``), an altitude below ``ground_z_m``
(``crash``) or a distance from the leader beyond ``flyaway_m`` (``flyaway``); the history up
to that instant is kept and the message says when and which agent.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr
from pydantic import BaseModel

from ._jit import jit
from .controllers import ControllerSpec, controller_step
from .disturbances import gust_at, quadratic_drag, wind_at
from .graph import Formation
from .results import build_dataset, package_version
from .trajectory import SumOfSines, sum_of_sines
from .vehicle import apply_mixer, plant_derivative

__all__ = ["SimulationResult", "SimulationSetup", "simulate", "STATUS_NAMES"]

OK, DIVERGED_NAN, DIVERGED_TILT, DIVERGED_CRASH, DIVERGED_FLYAWAY = 0, 1, 2, 3, 4
STATUS_NAMES = {
    OK: "ok",
    DIVERGED_NAN: "non-finite state (NaN/Inf)",
    DIVERGED_TILT: "tilt beyond the limit",
    DIVERGED_CRASH: "crash below the ground",
    DIVERGED_FLYAWAY: "fly-away from the leader",
}


@dataclass
class SimulationSetup:
    """Everything one run needs, as arrays (built from a scenario by :mod:`quadswarm.config`).

    Attributes
    ----------
    name : str
        Scenario name.
    controller : ControllerSpec
        The controller; ``controller_options`` its validated options.
    formation : Formation
        Graph and offsets.
    plant : (N, N_PLANT) array
        True plant parameters per agent (with parametric uncertainty).
    nominal : (N, 5) array
        Nominal parameters the controller uses: m, J_x, J_y, J_z, g.
    mixer : (4, 4) array
        Rotor mixer M of eq 10 (u = M Ω²); ``rotor_speed_max_radps`` and ``actuator_limits``.
    x0 : (N, 12) array
        Initial states.
    leader : SumOfSines
        Leader trajectory (3 axes).
    gusts : SumOfSines
        Six-axis gust accelerations, switched on at ``gust_on_s``; ``gust_gain`` (N, 6)
        scales them per agent (ones: accelerations; 1/m, 1/J: the paper's values read as
        forces and torques).
    wind : (n_w, n_streams, 3) array
        Total wind series [m/s] sampled every ``wind_dt_s``; agent i uses stream
        ``wind_stream[i]``; ``wind_drag_per_m`` (3,) is K_d of eq 64 [1/m].
    """

    name: str
    controller: ControllerSpec
    controller_options: BaseModel
    formation: Formation
    plant: np.ndarray
    nominal: np.ndarray
    mixer: np.ndarray
    rotor_speed_max_radps: float
    actuator_limits: bool
    x0: np.ndarray
    leader: SumOfSines
    gusts: SumOfSines
    gust_on_s: float
    gust_gain: np.ndarray
    wind: np.ndarray
    wind_dt_s: float
    wind_stream: np.ndarray
    wind_drag_per_m: np.ndarray
    duration_s: float
    dt_s: float
    control_period_s: float
    record_period_s: float
    tilt_limit_rad: float = math.pi / 2
    ground_z_m: float = -0.5
    flyaway_m: float = 100.0
    seed: int = 0
    attrs: dict[str, Any] = field(default_factory=dict)

    def steps(self) -> tuple[int, int, int]:
        """(plant steps, steps per control period, steps per record)."""
        n = _ratio(self.duration_s, self.dt_s, "duration_s", "dt_s")
        c = _ratio(self.control_period_s, self.dt_s, "control_period_s", "dt_s")
        r = _ratio(self.record_period_s, self.dt_s, "record_period_s", "dt_s")
        return n, c, r


def _ratio(a: float, b: float, na: str, nb: str) -> int:
    k = round(a / b)
    if k < 1 or abs(k * b - a) > 1e-9 * max(a, 1.0):
        raise ValueError(f"{na} = {a} must be a positive whole multiple of {nb} = {b}")
    return int(k)


@dataclass
class SimulationResult:
    """Outcome of :func:`simulate`."""

    dataset: xr.Dataset
    status: str
    message: str
    wall_time_s: float
    steps: int

    @property
    def ok(self) -> bool:
        """True when the run reached its end."""
        return self.status == "ok"


@jit
def swarm_derivative(t, x, u, omega_r, plant, gust_gain, gust_base, gust_terms, gust_on,
                     wind, wind_dt, wind_stream, kd, scratch, dx):
    """d/dt of the stacked state x (N, 12) at time t with held inputs (eq 11 per agent)."""
    gust, dist, wnd, tmp = scratch[0, :6], scratch[1, :6], scratch[2, :3], scratch[3:6, :6]
    gust_at(gust_base, gust_terms, gust_on, t, tmp, gust)
    for i in range(x.shape[0]):
        for k in range(6):
            dist[k] = gust[k] * gust_gain[i, k]
        wind_at(wind, wind_dt, t, wind_stream[i], wnd)
        quadratic_drag(x[i, 3:6], wnd, kd, dist)
        plant_derivative(x[i], u[i], omega_r[i], dist, plant[i], dx[i])


@jit
def axpy(out, x, a, k):
    """out = x + a k (elementwise, no temporaries)."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            out[i, j] = x[i, j] + a * k[i, j]


@jit
def rk4_combine(x, dt, k1, k2, k3, k4):
    """x += dt/6 (k1 + 2 k2 + 2 k3 + k4), in place."""
    h = dt / 6.0
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] += h * (k1[i, j] + 2.0 * k2[i, j] + 2.0 * k3[i, j] + k4[i, j])


@jit
def check_state(x, leader_pos, cos_tilt_limit, ground_z, flyaway):
    """Exit status of the stacked state: (status code, agent index)."""
    for i in range(x.shape[0]):
        for k in range(12):
            if not math.isfinite(x[i, k]):
                return DIVERGED_NAN, i
        if math.cos(x[i, 6]) * math.cos(x[i, 7]) < cos_tilt_limit:
            return DIVERGED_TILT, i
        if x[i, 2] < ground_z:
            return DIVERGED_CRASH, i
        dx, dy, dz = x[i, 0] - leader_pos[0], x[i, 1] - leader_pos[1], x[i, 2] - leader_pos[2]
        if dx * dx + dy * dy + dz * dz > flyaway * flyaway:
            return DIVERGED_FLYAWAY, i
    return OK, -1


@jit
def run_loop(x0, plant, gust_gain, mixer, mixer_inv, omega_max, limited, nominal,
             cid, cparams, cstate, work, ptr, idx, w, pin, offsets,
             leader_base, leader_terms, gust_base, gust_terms, gust_on,
             wind, wind_dt, wind_stream, kd, dt, n_steps, ctrl_every, rec_every,
             cos_tilt_limit, ground_z, flyaway,
             rec_x, rec_u, rec_att, rec_omega, rec_wind, rec_leader, rec_cvar, cvar_idx):
    """The compiled time loop of one run; returns (status, step, agent, records written).

    ``rec_*`` are preallocated record arrays (n_rec, …) filled in place; ``cstate`` is the
    controller state, advanced in place.
    """
    n = x0.shape[0]
    x = x0.copy()
    xt = np.empty_like(x)
    k1, k2, k3, k4 = np.empty_like(x), np.empty_like(x), np.empty_like(x), np.empty_like(x)
    u_cmd = np.zeros((n, 4))
    u = np.zeros((n, 4))
    att = np.zeros((n, 3))
    omega = np.zeros((n, 4))
    omega_r = np.zeros(n)
    leader = np.zeros((3, 3))
    scratch = np.zeros((6, 6))
    wnd = np.zeros(3)
    ctrl_dt = ctrl_every * dt
    n_rec = 0
    for step in range(n_steps + 1):
        t = step * dt
        sum_of_sines(leader_base, leader_terms, t, leader)
        record = step % rec_every == 0 and n_rec < rec_x.shape[0]
        if record:  # controller states as they are at t, before this instant's update
            for i in range(n):
                for c in range(cvar_idx.shape[0]):
                    rec_cvar[n_rec, i, c] = cstate[i, cvar_idx[c]]
        if step % ctrl_every == 0 and step < n_steps:
            controller_step(cid, t, x, leader, ptr, idx, w, pin, offsets, nominal, cparams,
                            cstate, ctrl_dt, u_cmd, att, work)
            for i in range(n):
                omega_r[i] = apply_mixer(u_cmd[i], mixer, mixer_inv, omega_max, limited,
                                         u[i], omega[i])
        if record:
            rec_x[n_rec] = x
            rec_u[n_rec] = u
            rec_att[n_rec] = att
            rec_omega[n_rec] = omega
            rec_leader[n_rec, 0:3] = leader[0]
            rec_leader[n_rec, 3:6] = leader[1]
            for i in range(n):
                wind_at(wind, wind_dt, t, wind_stream[i], wnd)
                rec_wind[n_rec, i] = wnd
            n_rec += 1
        if step == n_steps:
            break
        for i in range(n):
            for c in range(4):
                if not math.isfinite(u[i, c]):
                    return DIVERGED_NAN, step, i, n_rec
        # classical RK4 with the inputs held over the step
        swarm_derivative(t, x, u, omega_r, plant, gust_gain, gust_base, gust_terms, gust_on,
                         wind, wind_dt, wind_stream, kd, scratch, k1)
        axpy(xt, x, 0.5 * dt, k1)
        swarm_derivative(t + 0.5 * dt, xt, u, omega_r, plant, gust_gain, gust_base,
                         gust_terms, gust_on, wind, wind_dt, wind_stream, kd, scratch, k2)
        axpy(xt, x, 0.5 * dt, k2)
        swarm_derivative(t + 0.5 * dt, xt, u, omega_r, plant, gust_gain, gust_base,
                         gust_terms, gust_on, wind, wind_dt, wind_stream, kd, scratch, k3)
        axpy(xt, x, dt, k3)
        swarm_derivative(t + dt, xt, u, omega_r, plant, gust_gain, gust_base, gust_terms,
                         gust_on, wind, wind_dt, wind_stream, kd, scratch, k4)
        rk4_combine(x, dt, k1, k2, k3, k4)
        sum_of_sines(leader_base, leader_terms, t + dt, leader)
        status, agent = check_state(x, leader[0], cos_tilt_limit, ground_z, flyaway)
        if status != OK:
            return status, step + 1, agent, n_rec
    return OK, n_steps, -1, n_rec


def simulate(setup: SimulationSetup) -> SimulationResult:
    """Run one simulation; never raises for a diverging run (see the module docstring)."""
    n_steps, ctrl_every, rec_every = setup.steps()
    n = setup.formation.n_agents
    spec = setup.controller
    params, cstate = spec.build(setup.controller_options, setup.x0, ctrl_every * setup.dt_s)
    work = np.zeros((n, spec.n_work))
    cvar_idx = np.array([k for _, k in spec.recorded], dtype=np.int64)
    n_rec = n_steps // rec_every + 1
    rec = {
        "x": np.zeros((n_rec, n, 12)), "u": np.zeros((n_rec, n, 4)),
        "att": np.zeros((n_rec, n, 3)), "omega": np.zeros((n_rec, n, 4)),
        "wind": np.zeros((n_rec, n, 3)), "leader": np.zeros((n_rec, 6)),
        "cvar": np.zeros((n_rec, n, cvar_idx.size)),
    }
    f = setup.formation
    t0 = time.perf_counter()
    status, step, agent, written = run_loop(
        np.ascontiguousarray(setup.x0, dtype=float), setup.plant, setup.gust_gain,
        setup.mixer, np.linalg.inv(setup.mixer), float(setup.rotor_speed_max_radps),
        bool(setup.actuator_limits), setup.nominal, spec.id, params, cstate, work,
        f.neighbour_ptr, f.neighbour_idx, f.neighbour_weight, f.pinning, f.offsets_m,
        setup.leader.base, setup.leader.terms, setup.gusts.base, setup.gusts.terms,
        float(setup.gust_on_s), setup.wind, float(setup.wind_dt_s),
        setup.wind_stream.astype(np.int64), setup.wind_drag_per_m, float(setup.dt_s),
        n_steps, ctrl_every, rec_every, math.cos(setup.tilt_limit_rad),
        float(setup.ground_z_m), float(setup.flyaway_m),
        rec["x"], rec["u"], rec["att"], rec["omega"], rec["wind"], rec["leader"],
        rec["cvar"], cvar_idx,
    )
    wall = time.perf_counter() - t0
    t_fail = step * setup.dt_s
    if status == OK:
        label, message = "ok", f"completed {setup.duration_s:g} s"
    else:
        label = "diverged"
        message = (f"diverged at t = {t_fail:.4f} s: agent {agent + 1}: {STATUS_NAMES[status]}; "
                   f"history kept up to t = {(written - 1) * rec_every * setup.dt_s:.4f} s")
    k = slice(0, written)
    attrs = {
        "quadswarm_version": package_version(), "scenario": setup.name,
        "controller": spec.name, "seed": int(setup.seed), "dt_s": float(setup.dt_s),
        "control_period_s": float(setup.control_period_s), "status": label,
        "message": message, **setup.attrs,
    }
    ds = build_dataset(
        time_s=np.arange(written) * rec_every * setup.dt_s, state=rec["x"][k],
        control=rec["u"][k], desired_attitude=rec["att"][k], rotor_speed=rec["omega"][k],
        wind_mps=rec["wind"][k], leader_position_m=rec["leader"][k, 0:3],
        leader_velocity_mps=rec["leader"][k, 3:6], controller_state=rec["cvar"][k],
        controller_var_names=[name for name, _ in spec.recorded], formation=f, attrs=attrs,
    )
    return SimulationResult(ds, label, message, wall, int(step))
