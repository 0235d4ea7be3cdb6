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
from numba import prange
from pydantic import BaseModel

from ._jit import jit, jit_inline, jit_parallel
from .controllers import ControllerSpec, controller_step
from .disturbances import gust_at, quadratic_drag, wind_at
from .graph import Formation
from .results import build_dataset, package_version
from .trajectory import SumOfSines, sum_of_sines
from .vehicle import apply_mixer, plant_derivative

__all__ = ["STATUS_NAMES", "SimulationResult", "SimulationSetup", "simulate", "simulate_batch"]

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
    ground_z_m: float = -0.05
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


@jit_inline
def swarm_derivative(t, x, u, omega_r, plant, gust_gain, gust, wind, wind_dt, wind_stream, kd,
                     scratch, dx):
    """d/dt of the stacked state x (N, 12) at time t with held inputs (eq 11 per agent);
    ``gust`` (6,) is the gust acceleration at t."""
    dist, wnd = scratch[1, :6], scratch[2, :3]
    for i in range(x.shape[0]):
        for k in range(6):
            dist[k] = gust[k] * gust_gain[i, k]
        wind_at(wind, wind_dt, t, wind_stream[i], wnd)
        quadratic_drag(x[i, 3:6], wnd, kd, dist)
        plant_derivative(x[i], u[i], omega_r[i], dist, plant[i], dx[i])


@jit_inline
def axpy(out, x, a, k):
    """out = x + a k (elementwise, no temporaries)."""
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            out[i, j] = x[i, j] + a * k[i, j]


@jit_inline
def rk4_combine(x, dt, k1, k2, k3, k4):
    """x += dt/6 (k1 + 2 k2 + 2 k3 + k4), in place."""
    h = dt / 6.0
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] += h * (k1[i, j] + 2.0 * k2[i, j] + 2.0 * k3[i, j] + k4[i, j])


@jit_inline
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
    scratch = np.zeros((3, 6))
    tmp = np.zeros((3, 6))
    g0, gh, g1 = np.zeros(6), np.zeros(6), np.zeros(6)
    was_active = False
    wnd = np.zeros(3)
    ctrl_dt = ctrl_every * dt
    n_rec = 0
    for step in range(n_steps + 1):
        t = step * dt
        if step == 0:  # later steps reuse the end-of-step evaluation below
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
        # classical RK4 with the inputs held over the step; gusts depend on time only, so
        # they are evaluated once per distinct stage time (t, t + dt/2, t + dt)
        # they are switched on for whole steps (from the first step starting at or after
        # gust_on), so that RK4 never straddles the switch
        active = t >= gust_on
        if active and was_active:
            g0[:] = g1
        else:
            gust_at(gust_base, gust_terms, active, t, tmp, g0)
        gust_at(gust_base, gust_terms, active, t + 0.5 * dt, tmp, gh)
        gust_at(gust_base, gust_terms, active, t + dt, tmp, g1)
        was_active = active
        swarm_derivative(t, x, u, omega_r, plant, gust_gain, g0, wind, wind_dt, wind_stream,
                         kd, scratch, k1)
        axpy(xt, x, 0.5 * dt, k1)
        swarm_derivative(t + 0.5 * dt, xt, u, omega_r, plant, gust_gain, gh, wind, wind_dt,
                         wind_stream, kd, scratch, k2)
        axpy(xt, x, 0.5 * dt, k2)
        swarm_derivative(t + 0.5 * dt, xt, u, omega_r, plant, gust_gain, gh, wind, wind_dt,
                         wind_stream, kd, scratch, k3)
        axpy(xt, x, dt, k3)
        swarm_derivative(t + dt, xt, u, omega_r, plant, gust_gain, g1, wind, wind_dt,
                         wind_stream, kd, scratch, k4)
        rk4_combine(x, dt, k1, k2, k3, k4)
        sum_of_sines(leader_base, leader_terms, (step + 1) * dt, leader)
        status, agent = check_state(x, leader[0], cos_tilt_limit, ground_z, flyaway)
        if status != OK:
            return status, step + 1, agent, n_rec
    return OK, n_steps, -1, n_rec


# argument positions of run_loop that are per-run arrays in a batch (the rest is shared)
_PER_RUN = ("x0", "plant", "gust_gain", "nominal", "cparams", "cstate", "work", "wind",
            "wind_stream", "kd")
_RECORDS = ("rec_x", "rec_u", "rec_att", "rec_omega", "rec_wind", "rec_leader", "rec_cvar")


def _loop_arguments(setup: SimulationSetup) -> dict[str, Any]:
    """The inputs of :func:`run_loop` for one setup, by name, in call order."""
    n_steps, ctrl_every, rec_every = setup.steps()
    n = setup.formation.n_agents
    spec = setup.controller
    params, cstate = spec.build(setup.controller_options, setup.x0, ctrl_every * setup.dt_s)
    f = setup.formation
    return {
        "x0": np.ascontiguousarray(setup.x0, dtype=float), "plant": setup.plant,
        "gust_gain": setup.gust_gain, "mixer": setup.mixer,
        "mixer_inv": np.linalg.inv(setup.mixer),
        "omega_max": float(setup.rotor_speed_max_radps), "limited": bool(setup.actuator_limits),
        "nominal": setup.nominal, "cid": spec.id, "cparams": params, "cstate": cstate,
        "work": np.zeros((n, spec.n_work)), "ptr": f.neighbour_ptr, "idx": f.neighbour_idx,
        "w": f.neighbour_weight, "pin": f.pinning, "offsets": f.offsets_m,
        "leader_base": setup.leader.base, "leader_terms": setup.leader.terms,
        "gust_base": setup.gusts.base, "gust_terms": setup.gusts.terms,
        "gust_on": float(setup.gust_on_s), "wind": setup.wind, "wind_dt": float(setup.wind_dt_s),
        "wind_stream": setup.wind_stream.astype(np.int64), "kd": setup.wind_drag_per_m,
        "dt": float(setup.dt_s), "n_steps": n_steps, "ctrl_every": ctrl_every,
        "rec_every": rec_every, "cos_tilt_limit": math.cos(setup.tilt_limit_rad),
        "ground_z": float(setup.ground_z_m), "flyaway": float(setup.flyaway_m),
    }


def _record_arrays(setup: SimulationSetup, batch: tuple[int, ...] = ()) -> dict[str, np.ndarray]:
    n_steps, _, rec_every = setup.steps()
    n, n_rec = setup.formation.n_agents, n_steps // rec_every + 1
    n_cvar = len(setup.controller.recorded)
    shapes = {"rec_x": (n, 12), "rec_u": (n, 4), "rec_att": (n, 3), "rec_omega": (n, 4),
              "rec_wind": (n, 3), "rec_leader": (6,), "rec_cvar": (n, n_cvar)}
    out = {k: np.zeros((*batch, n_rec, *shape)) for k, shape in shapes.items()}
    out["cvar_idx"] = np.array([k for _, k in setup.controller.recorded], dtype=np.int64)
    return out


def _result(setup: SimulationSetup, rec: dict[str, np.ndarray], status: int, step: int,
            agent: int, written: int, wall: float) -> SimulationResult:
    _, _, rec_every = setup.steps()
    spec = setup.controller
    if status == OK:
        label, message = "ok", f"completed {setup.duration_s:g} s"
    else:
        label = "diverged"
        message = (f"diverged at t = {step * setup.dt_s:.4f} s: agent {agent + 1}: "
                   f"{STATUS_NAMES[status]}; history kept up to "
                   f"t = {(written - 1) * rec_every * setup.dt_s:.4f} s")
    k = slice(0, written)
    attrs = {
        "quadswarm_version": package_version(), "scenario": setup.name,
        "controller": spec.name, "seed": int(setup.seed), "dt_s": float(setup.dt_s),
        "control_period_s": float(setup.control_period_s), "status": label,
        "message": message, **setup.attrs,
    }
    ds = build_dataset(
        time_s=np.arange(written) * rec_every * setup.dt_s, state=rec["rec_x"][k],
        control=rec["rec_u"][k], desired_attitude=rec["rec_att"][k],
        rotor_speed=rec["rec_omega"][k], wind_mps=rec["rec_wind"][k],
        leader_position_m=rec["rec_leader"][k, 0:3],
        leader_velocity_mps=rec["rec_leader"][k, 3:6], controller_state=rec["rec_cvar"][k],
        controller_var_names=[name for name, _ in spec.recorded], formation=setup.formation,
        attrs=attrs,
    )
    return SimulationResult(ds, label, message, wall, int(step))


def simulate(setup: SimulationSetup) -> SimulationResult:
    """Run one simulation; never raises for a diverging run (see the module docstring)."""
    args = _loop_arguments(setup)
    rec = _record_arrays(setup)
    run_loop(*{**args, "n_steps": 0}.values(), *rec.values())  # compile (or load) first
    t0 = time.perf_counter()
    status, step, agent, written = run_loop(*args.values(), *rec.values())
    wall = time.perf_counter() - t0
    return _result(setup, rec, status, step, agent, written, wall)


@jit_parallel
def run_batch_loop(x0, plant, gust_gain, mixer, mixer_inv, omega_max, limited, nominal,
                   cid, cparams, cstate, work, ptr, idx, w, pin, offsets,
                   leader_base, leader_terms, gust_base, gust_terms, gust_on,
                   wind, wind_dt, wind_stream, kd, dt, n_steps, ctrl_every, rec_every,
                   cos_tilt_limit, ground_z, flyaway,
                   rec_x, rec_u, rec_att, rec_omega, rec_wind, rec_leader, rec_cvar, cvar_idx,
                   outcome):
    """:func:`run_loop` for B independent runs on all cores; the per-run inputs and records
    have a leading batch axis; ``outcome`` (B, 4) gets (status, step, agent, records)."""
    for b in prange(x0.shape[0]):
        st, k, a, nrec = run_loop(
            x0[b], plant[b], gust_gain[b], mixer, mixer_inv, omega_max, limited, nominal[b],
            cid, cparams[b], cstate[b], work[b], ptr, idx, w, pin, offsets,
            leader_base, leader_terms, gust_base, gust_terms, gust_on,
            wind[b], wind_dt, wind_stream[b], kd[b], dt, n_steps, ctrl_every, rec_every,
            cos_tilt_limit, ground_z, flyaway,
            rec_x[b], rec_u[b], rec_att[b], rec_omega[b], rec_wind[b], rec_leader[b],
            rec_cvar[b], cvar_idx)
        outcome[b, 0], outcome[b, 1], outcome[b, 2], outcome[b, 3] = st, k, a, nrec


def simulate_batch(setups: list[SimulationSetup]) -> list[SimulationResult]:
    """Run B setups of one structure as one compiled call over all cores.

    The runs may differ in seed, parametric uncertainty, initial state, wind and controller
    gains; they must share the formation, the controller, the leader and gust model and the
    timing. Run for run, the results equal those of :func:`simulate`. ``wall_time_s`` of each
    result is the batch's wall time divided by B.
    """
    if not setups:
        return []
    per_run = [_loop_arguments(s) for s in setups]
    first = per_run[0]
    for b, args in enumerate(per_run[1:], start=1):
        for key, value in args.items():
            ref = first[key]
            same = (np.shape(value) == np.shape(ref) if key in _PER_RUN
                    else np.array_equal(value, ref))
            if not same:
                raise ValueError(f"batch run {b} differs from run 0 in {key!r}: a batch needs "
                                 "one scenario structure (formation, controller, timing)")
    args = {k: (np.ascontiguousarray(np.stack([a[k] for a in per_run])) if k in _PER_RUN
                else v) for k, v in first.items()}
    rec = _record_arrays(setups[0], (len(setups),))
    outcome = np.zeros((len(setups), 4), dtype=np.int64)
    run_batch_loop(*{**args, "n_steps": 0}.values(), *rec.values(), outcome)  # compile first
    t0 = time.perf_counter()
    run_batch_loop(*args.values(), *rec.values(), outcome)
    wall = (time.perf_counter() - t0) / len(setups)
    results = []
    for b, setup in enumerate(setups):
        rec_b = {k: v[b] for k, v in rec.items() if k != "cvar_idx"}
        results.append(_result(setup, rec_b, *outcome[b], wall))
    return results
