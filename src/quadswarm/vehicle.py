"""Quadcopter vehicle model: parameters, rotor mixer and rigid-body dynamics (eqs 8-13).

State of one agent, 12 floats (SI units, radians)::

    [x, y, z, ẋ, ẏ, ż, φ, θ, ψ, φ̇, θ̇, ψ̇]  =  [ξ (m), ν (m/s), η (rad), η̇ (rad/s)]

(world-frame position and velocity, Euler angles and their rates; the slices start at
:data:`POS`, :data:`VEL`, :data:`ATT`, :data:`RATE`; the paper orders it ``[x, ẋ, y, ẏ, …]``,
eq 13, the content is the same). Inputs, 4 floats: ``[u_z (N), u_φ, u_θ, u_ψ (N m)]``.

The plant integrates eq 11 as printed (Euler-angle rates in the rotational equations, the
paper's small-angle form of eq 8). Its parameters are one :data:`PLANT` record per agent, so
that the compiled loop reads them by name and needs no Python objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ._jit import jit, jit_inline

__all__ = [
    "ATT",
    "PLANT",
    "POS",
    "QuadParams",
    "RATE",
    "VEL",
    "BODY_FIELDS",
    "apply_mixer",
    "body_constants",
    "mixer_matrix",
    "plant_derivative",
    "plant_derivative_trig",
    "rigid_body_accelerations",
    "rotation_matrix",
]

POS, VEL, ATT, RATE = 0, 3, 6, 9
"""First index of ξ [m], ν [m/s], η [rad], η̇ [rad/s] in an agent's 12-float state."""

PLANT = np.dtype([
    ("mass_kg", "f8"), ("inertia_kgm2", "f8", (3,)), ("rotor_inertia_kgm2", "f8"),
    ("drag_Ns_per_m", "f8", (3,)),  # translational drag k̄ [N s/m]
    ("friction_Nms2", "f8", (3,)),  # aerodynamic friction k̄ [N m s²]
    ("friction_odd", "?"),  # True: −k̄ φ̇|φ̇|; False: literal −k̄ φ̇² (eq 11)
    ("gravity_mps2", "f8"),
], align=True)
"""The plant parameters of one agent as the compiled loop reads them (eq 11)."""


@dataclass(frozen=True)
class QuadParams:
    """Physical parameters of one quadcopter (SI units).

    Attributes
    ----------
    mass_kg : float
        Mass m [kg].
    inertia_kgm2 : tuple of 3 floats
        Principal moments (J_x, J_y, J_z) [kg m²].
    rotor_inertia_kgm2 : float
        Rotor inertia J_r of the gyroscopic term [kg m²].
    drag_Ns_per_m : tuple of 3 floats
        Translational drag coefficients (k̄_x, k̄_y, k̄_z) [N s/m] (eq 11, F_a of eq 8).
    friction_Nms2 : tuple of 3 floats
        Aerodynamic friction coefficients (k̄_φ, k̄_θ, k̄_ψ) [N m s²] (eq 11, τ_a of eq 8).
    arm_length_m : float
        Distance l from the centre of mass to each rotor [m].
    thrust_coeff : float
        κ_t: rotor thrust = κ_t Ω² [N s²] (eq 10).
    yaw_coeff : float
        κ_d: rotor reaction torque = κ_d Ω² [N m s²] (eq 10).
    rotor_speed_max_radps : float
        Maximum rotor speed [rad/s], used only when actuator limits are switched on.
    gravity_mps2 : float
        Gravitational acceleration g [m/s²].
    assumed : tuple of str
        Names of the fields whose values are assumptions (not given by the paper).
    """

    mass_kg: float
    inertia_kgm2: tuple[float, float, float]
    rotor_inertia_kgm2: float
    drag_Ns_per_m: tuple[float, float, float]
    friction_Nms2: tuple[float, float, float]
    arm_length_m: float
    thrust_coeff: float
    yaw_coeff: float
    rotor_speed_max_radps: float
    gravity_mps2: float = 9.81
    assumed: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        positive = {
            "mass_kg": self.mass_kg,
            "arm_length_m": self.arm_length_m,
            "thrust_coeff": self.thrust_coeff,
            "yaw_coeff": self.yaw_coeff,
            "rotor_speed_max_radps": self.rotor_speed_max_radps,
            "gravity_mps2": self.gravity_mps2,
        }
        positive.update({f"inertia_kgm2[{k}]": v for k, v in enumerate(self.inertia_kgm2)})
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"vehicle parameter {name} must be positive, got {value}")
        nonneg = [self.rotor_inertia_kgm2, *self.drag_Ns_per_m, *self.friction_Nms2]
        if any(not (math.isfinite(v) and v >= 0) for v in nonneg):
            raise ValueError("rotor inertia, drag and friction coefficients must be >= 0")

    @classmethod
    def dji_f450(cls) -> QuadParams:
        """DJI F450 preset.

        Mass and inertia are the paper's: its scenario 1 prints the +20 % values
        (1.963 kg; 0.027, 0.029, 0.041 kg m²), so the nominal ones are those / 1.2
        (paper-notes §1; Table 1 itself did not survive). Everything else is **assumed**
        F450-class data (the paper's values are not recoverable): arm 0.225 m (half the
        450 mm diagonal), κ_t = 9e-6 N s² and Ω_max = 1000 rad/s (≈ 9 N per rotor, 36 N in
        total), κ_d = 1.5e-7 N m s², J_r = 6e-5 kg m², k̄ = 0.01 N s/m, k̄_η = 1e-3 N m s².
        """
        return cls(
            mass_kg=1.963 / 1.2,
            inertia_kgm2=(0.027 / 1.2, 0.029 / 1.2, 0.041 / 1.2),
            rotor_inertia_kgm2=6e-5,
            drag_Ns_per_m=(0.01, 0.01, 0.01),
            friction_Nms2=(1e-3, 1e-3, 1e-3),
            arm_length_m=0.225,
            thrust_coeff=9e-6,
            yaw_coeff=1.5e-7,
            rotor_speed_max_radps=1000.0,
            assumed=(
                "rotor_inertia_kgm2",
                "drag_Ns_per_m",
                "friction_Nms2",
                "arm_length_m",
                "thrust_coeff",
                "yaw_coeff",
                "rotor_speed_max_radps",
            ),
        )

    def with_overrides(self, **values: object) -> QuadParams:
        """Copy with some fields replaced (validated again); overridden fields are no longer
        marked as assumed."""
        known = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "assumed"}
        unknown = set(values) - set(known)
        if unknown:
            raise ValueError(f"unknown vehicle parameter(s): {', '.join(sorted(unknown))}")
        clean: dict[str, object] = {}
        for name, value in values.items():
            if isinstance(known[name], tuple):
                if not (isinstance(value, list | tuple) and len(value) == len(known[name])):
                    raise ValueError(f"vehicle parameter {name} needs a list of "
                                     f"{len(known[name])} numbers, got {value!r}")
                clean[name] = tuple(float(v) for v in value)
            elif isinstance(value, int | float) and not isinstance(value, bool):
                clean[name] = float(value)
            else:
                raise ValueError(f"vehicle parameter {name} needs a number, got {value!r}")
        assumed = tuple(a for a in self.assumed if a not in values)
        return replace(self, **clean, assumed=assumed)

    def scaled(self, mass_factor: float = 0.0, inertia_factor: float = 0.0) -> QuadParams:
        """Parametric uncertainty of Remark 2: m (1 + p_m), J (1 + p_J)."""
        if mass_factor <= -1 or inertia_factor <= -1:
            raise ValueError("uncertainty factors must be > -1 (mass and inertia stay positive)")
        return replace(
            self,
            mass_kg=self.mass_kg * (1 + mass_factor),
            inertia_kgm2=tuple(j * (1 + inertia_factor) for j in self.inertia_kgm2),
        )

    @property
    def hover_thrust_N(self) -> float:
        """Thrust that balances gravity, m g [N]."""
        return self.mass_kg * self.gravity_mps2

    def plant_record(
        self,
        drag: bool = True,
        gyroscopic: bool = True,
        friction: bool = True,
        friction_odd: bool = False,
    ) -> np.ndarray:
        """The :data:`PLANT` record (0-d array) for :func:`plant_derivative`.

        The modeling-uncertainty terms of Assumption 1 / eq 12 (drag F_a, gyroscopic τ_g,
        friction τ_a) are switched off by zeroing their coefficients.
        """
        p = np.zeros((), PLANT)
        p["mass_kg"] = self.mass_kg
        p["inertia_kgm2"] = self.inertia_kgm2
        p["rotor_inertia_kgm2"] = self.rotor_inertia_kgm2 if gyroscopic else 0.0
        p["drag_Ns_per_m"] = self.drag_Ns_per_m if drag else 0.0
        p["friction_Nms2"] = self.friction_Nms2 if friction else 0.0
        p["friction_odd"] = friction_odd
        p["gravity_mps2"] = self.gravity_mps2
        return p


def mixer_matrix(params: QuadParams) -> np.ndarray:
    """Rotor mixer of eq 10 for a consistent X configuration: ``u = M Ω²``.

    The paper's sign patterns of eq 10 and of ω_r are not mutually consistent (paper-notes
    §1); this one is. Body axes x forward, y left, z up. Rotors 1 front-right, 2 front-left,
    3 rear-left, 4 rear-right at (±l/√2, ±l/√2). Rotors 1 and 3 spin about body +z, 2 and 4
    about −z (s_k = +1, −1, +1, −1), so the residual speed of the gyroscopic terms is
    ω_r = Σ s_k Ω_k = Ω1 − Ω2 + Ω3 − Ω4 (eq 11, rotor momentum J_r ω_r along +z), and each
    rotor's drag reacts on the body against its spin: yaw torque −κ_d Σ s_k Ω_k².
    Rows: thrust Σ κ_t Ω², roll κ_t Σ y_k Ω², pitch −κ_t Σ x_k Ω², yaw −κ_d Σ s_k Ω².
    """
    a = params.arm_length_m / math.sqrt(2.0)
    kt, kd = params.thrust_coeff, params.yaw_coeff
    x = np.array([a, a, -a, -a])
    y = np.array([-a, a, a, -a])
    spin = np.array([1.0, -1.0, 1.0, -1.0])
    return np.vstack([kt * np.ones(4), kt * y, -kt * x, -kd * spin])


@jit
def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-world rotation R_t of eq 9 (ZYX Euler angles)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    r = np.empty((3, 3))
    r[0, 0] = cp * ct
    r[0, 1] = cp * st * sf - sp * cf
    r[0, 2] = cp * st * cf + sp * sf
    r[1, 0] = sp * ct
    r[1, 1] = sp * st * sf + cp * cf
    r[1, 2] = sp * st * cf - cp * sf
    r[2, 0] = -st
    r[2, 1] = ct * sf
    r[2, 2] = ct * cf
    return r


BODY_FIELDS = 13
"""Length of :func:`body_constants`: m, J_x, J_y, J_z, J_r, k̄_v (3), k̄_a (3), odd, g."""


@jit_inline
def body_constants(p):
    """The :data:`PLANT` record ``p`` as the tuple :func:`rigid_body_accelerations` reads:
    (m [kg], J_x, J_y, J_z, J_r [kg m²], drag k̄_v (3) [N s/m], friction k̄_a (3) [N m s²],
    1.0 for the odd friction form else 0.0, g [m/s²])."""
    j, kv, ka = p.inertia_kgm2, p.drag_Ns_per_m, p.friction_Nms2
    return (p.mass_kg, j[0], j[1], j[2], p.rotor_inertia_kgm2, kv[0], kv[1], kv[2], ka[0],
            ka[1], ka[2], 1.0 if p.friction_odd else 0.0, p.gravity_mps2)


@jit_inline
def rigid_body_accelerations(trig, v, w, u, omega_r, body, d):
    """The accelerations of eq 11 for one agent: (ẍ, ÿ, z̈ [m/s²], φ̈, θ̈, ψ̈ [rad/s²]).

    Written once for both state layouts (:func:`plant_derivative`, one agent's row;
    :func:`quadswarm.lanes.plant_lanes`, lanes of many) and branch-free, so that a loop over
    lanes that calls it vectorizes.

    Parameters
    ----------
    trig : tuple of 6 floats
        (sin φ, cos φ, sin θ, cos θ, sin ψ, cos ψ).
    v, w : tuples of 3 floats
        World velocity ν [m/s] and Euler-angle rates η̇ [rad/s].
    u : tuple of 4 floats
        Applied thrust [N] and torques [N m].
    omega_r : float
        Residual rotor speed Ω1 − Ω2 + Ω3 − Ω4 [rad/s] (gyroscopic term).
    body : tuple
        :func:`body_constants`.
    d : tuple of 6 floats
        External disturbances as accelerations [m/s², rad/s²] added to (ẍ, ÿ, z̈, φ̈, θ̈, ψ̈)
        (eqs 62 and 64 give them in these units; eq 11 writes them inside the 1/m bracket).
    """
    sf, cf, st, ct, sp, cp = trig
    dphi, dtheta, dpsi = w
    m, jx, jy, jz, jr, kv0, kv1, kv2, ka0, ka1, ka2, odd, g = body
    uz = u[0]
    ax = ((cf * st * cp + sf * sp) * uz - kv0 * v[0]) / m + d[0]
    ay = ((cf * st * sp - sf * cp) * uz - kv1 * v[1]) / m + d[1]
    az = (cf * ct * uz - kv2 * v[2]) / m - g + d[2]
    # friction: -k φ̇|φ̇| (odd) or the literal -k φ̇² (a select, no branch)
    fphi = dphi * (abs(dphi) if odd != 0.0 else dphi)
    ftheta = dtheta * (abs(dtheta) if odd != 0.0 else dtheta)
    fpsi = dpsi * (abs(dpsi) if odd != 0.0 else dpsi)
    aphi = ((jy - jz) * dtheta * dpsi - jr * dtheta * omega_r - ka0 * fphi + u[1]) / jx
    atheta = ((jz - jx) * dphi * dpsi + jr * dphi * omega_r - ka1 * ftheta + u[2]) / jy
    apsi = ((jx - jy) * dphi * dtheta - ka2 * fpsi + u[3]) / jz
    return ax, ay, az, aphi + d[3], atheta + d[4], apsi + d[5]


@jit_inline
def plant_derivative(x, u, omega_r, accel_dist, p, out):
    """Right-hand side of eq 11 for one agent, written into ``out`` (12,).

    Parameters
    ----------
    x : (12,) array
        State ``[ξ, ν, η, η̇]``.
    u : (4,) array
        Applied thrust [N] and torques [N m].
    omega_r : float
        Residual rotor speed Ω1 − Ω2 + Ω3 − Ω4 [rad/s] (gyroscopic term).
    accel_dist : (6,) array
        External disturbances as accelerations (:func:`rigid_body_accelerations`).
    p : PLANT record
        The agent's true parameters (:meth:`QuadParams.plant_record`).
    """
    phi, theta, psi = x[ATT], x[ATT + 1], x[ATT + 2]
    trig = (math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta), math.sin(psi),
            math.cos(psi))
    plant_derivative_trig(trig, x, u, omega_r, accel_dist, p, out)


@jit_inline
def plant_derivative_trig(trig, x, u, omega_r, accel_dist, p, out):
    """:func:`plant_derivative` with the sines and cosines of the agent's angles given,
    ``trig`` = (sin φ, cos φ, sin θ, cos θ, sin ψ, cos ψ)."""
    a = rigid_body_accelerations(
        trig, (x[VEL], x[VEL + 1], x[VEL + 2]), (x[RATE], x[RATE + 1], x[RATE + 2]),
        (u[0], u[1], u[2], u[3]), omega_r, body_constants(p),
        (accel_dist[0], accel_dist[1], accel_dist[2], accel_dist[3], accel_dist[4],
         accel_dist[5]))
    for k in range(3):
        out[POS + k] = x[VEL + k]
        out[ATT + k] = x[RATE + k]
        out[VEL + k] = a[k]
        out[RATE + k] = a[3 + k]


IDEAL, TORQUE_PRIORITY, THRUST_PRIORITY = 0, 1, 2
"""``limited`` of :func:`apply_mixer`: ideal actuators, or rotor-speed limits with the torques
or the thrust given priority (``vehicle.allocation``)."""


@jit_inline
def apply_mixer(u_cmd, mixer, mixer_inv, omega_max, limited, u_out, omega_out):
    """Rotor speeds from commanded inputs (eq 10 inverted), optionally with speed limits.

    ``Ω² = M⁻¹ u``. With ``limited`` = :data:`IDEAL` the actuator is ideal (``u`` applied as
    commanded, the paper's setting) and Ω = sqrt(max(Ω², 0)) is only reported. Otherwise the
    squared speeds must lie in ``[0, Ω_max²]``. :data:`TORQUE_PRIORITY`, as in common flight
    stacks' "air mode": the collective part (the same for all four rotors in an X
    configuration) is moved into the feasible range first, and only if no collective fits are
    the torques scaled down; the thrust can then exceed the command. :data:`THRUST_PRIORITY`:
    the collective is the commanded one (within the range) and the torques are scaled down
    until they fit around it. The applied inputs are then ``M Ω²``. Returns the residual speed
    ω_r = Ω1 − Ω2 + Ω3 − Ω4.
    """
    w2max = omega_max * omega_max
    collective = mixer_inv[0, 0] * u_cmd[0]
    lo, hi, tmin, tmax = -1e300, 1e300, 1e300, -1e300
    for r in range(4):
        tp = 0.0
        for c in range(1, 4):
            tp += mixer_inv[r, c] * u_cmd[c]
        omega_out[r] = tp  # torque part, for now
        lo, hi = max(lo, -tp), min(hi, w2max - tp)
        tmin, tmax = min(tmin, tp), max(tmax, tp)
    scale = 1.0
    if limited == THRUST_PRIORITY:
        collective = min(max(collective, 0.0), w2max)
        for r in range(4):
            tp = omega_out[r]
            if tp > 0.0:
                scale = min(scale, (w2max - collective) / tp)
            elif tp < 0.0:
                scale = min(scale, collective / -tp)
    elif limited:
        if lo <= hi:
            collective = min(max(collective, lo), hi)
        else:  # torques alone exceed the speed range: scale them to fit exactly
            scale = w2max / (tmax - tmin)
            collective = -scale * tmin
    for r in range(4):
        w2 = collective + scale * omega_out[r]
        omega_out[r] = math.sqrt(w2) if w2 > 0.0 else 0.0
    for c in range(4):
        if limited:
            acc = 0.0
            for r in range(4):
                acc += mixer[c, r] * omega_out[r] * omega_out[r]
            u_out[c] = acc
        else:
            u_out[c] = u_cmd[c]
    return omega_out[0] - omega_out[1] + omega_out[2] - omega_out[3]
