"""Physics of the vehicle model (eqs 9-11): trim, free fall, mixer, rotation matrix."""

import math

import numpy as np
import pytest

from quadswarm.vehicle import (
    THRUST_PRIORITY,
    TORQUE_PRIORITY,
    QuadParams,
    apply_mixer,
    mixer_matrix,
    plant_derivative,
    rotation_matrix,
)

F450 = QuadParams.dji_f450()


def deriv(x, u, p, omega_r=0.0, dist=None):
    out = np.zeros(12)
    plant_derivative(np.asarray(x, float), np.asarray(u, float), omega_r,
                     np.zeros(6) if dist is None else np.asarray(dist, float), p, out)
    return out


def test_preset_matches_paper_mass_and_inertia():
    scaled = F450.scaled(0.2, 0.2)
    assert scaled.mass_kg == pytest.approx(1.963)
    assert scaled.inertia_kgm2 == pytest.approx((0.027, 0.029, 0.041))
    assert "thrust_coeff" in F450.assumed and "mass_kg" not in F450.assumed


def test_hover_trim_gives_zero_acceleration():
    p = F450.plant_record()
    x = np.zeros(12)
    x[0:3] = (1.0, -2.0, 3.0)
    x[8] = 0.7  # any yaw: thrust stays vertical at zero roll and pitch
    d = deriv(x, [F450.hover_thrust_N, 0, 0, 0], p)
    np.testing.assert_allclose(d, 0.0, atol=1e-12)


def test_free_fall_gives_minus_g():
    p = F450.plant_record(drag=False)
    x = np.zeros(12)
    x[5] = -3.0  # falling; without drag only gravity acts
    d = deriv(x, [0, 0, 0, 0], p)
    assert d[5] == pytest.approx(-F450.gravity_mps2)
    assert d[2] == pytest.approx(-3.0)
    np.testing.assert_allclose(d[[3, 4, 9, 10, 11]], 0.0)


def test_drag_opposes_velocity_and_friction_forms():
    p = F450.plant_record()
    x = np.zeros(12)
    x[3] = 2.0
    x[9] = -1.5
    d = deriv(x, [F450.hover_thrust_N, 0, 0, 0], p)
    assert d[3] == pytest.approx(-0.01 * 2.0 / F450.mass_kg)
    # literal −k̄ φ̇² pushes the same way whatever the sign of φ̇; the odd form opposes φ̇
    assert d[9] < 0
    d_odd = deriv(x, [F450.hover_thrust_N, 0, 0, 0], F450.plant_record(friction_odd=True))
    assert d_odd[9] > 0


def test_gyroscopic_term_couples_roll_and_pitch():
    p = F450.plant_record(drag=False, friction=False)
    x = np.zeros(12)
    x[10] = 2.0  # pitch rate
    d = deriv(x, [F450.hover_thrust_N, 0, 0, 0], p, omega_r=100.0)
    assert d[9] == pytest.approx(-F450.rotor_inertia_kgm2 * 2.0 * 100.0 / F450.inertia_kgm2[0])


def test_acceleration_disturbances_add_directly():
    p = F450.plant_record(drag=False, friction=False)
    d = deriv(np.zeros(12), [F450.hover_thrust_N, 0, 0, 0], p, dist=[1, 2, 3, 0.1, 0.2, 0.3])
    np.testing.assert_allclose(d[3:6], [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(d[9:12], [0.1, 0.2, 0.3], atol=1e-12)


def test_rotation_matrix_orthonormal_and_matches_eq11():
    rng = np.random.default_rng(0)
    for phi, theta, psi in rng.uniform(-3, 3, size=(50, 3)):
        r = rotation_matrix(phi, theta, psi)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta),
                                  math.sin(theta), math.cos(psi), math.sin(psi))
        np.testing.assert_allclose(
            r[:, 2], [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct], atol=1e-12)


def test_mixer_round_trip_and_hover_speeds():
    m = mixer_matrix(F450)
    inv = np.linalg.inv(m)
    np.testing.assert_allclose(m @ inv, np.eye(4), atol=1e-9)
    u = np.array([F450.hover_thrust_N, 0.0, 0.0, 0.0])
    u_out, omega = np.zeros(4), np.zeros(4)
    wr = apply_mixer(u, m, inv, F450.rotor_speed_max_radps, False, u_out, omega)
    hover = math.sqrt(F450.hover_thrust_N / (4 * F450.thrust_coeff))
    np.testing.assert_allclose(omega, hover)
    assert wr == pytest.approx(0.0, abs=1e-9)
    u = np.array([18.0, 0.3, -0.2, 0.05])
    apply_mixer(u, m, inv, F450.rotor_speed_max_radps, False, u_out, omega)
    np.testing.assert_allclose(m @ omega**2, u, rtol=1e-10)


def test_mixer_signs_are_physical():
    m = mixer_matrix(F450)
    # left rotors (2: front-left, 3: rear-left) faster -> positive roll torque about x (forward)
    assert m[1] @ np.array([0, 1, 1, 0]) > 0
    # rear rotors (3, 4) faster -> nose up... torque about y (left) is positive
    assert m[2] @ np.array([0, 0, 1, 1]) > 0
    # rotors counted positive in ω_r = Ω1 − Ω2 + Ω3 − Ω4 spin about +z; their drag reacts on
    # the body about −z, so speeding them up yaws the body the other way (momentum balance)
    np.testing.assert_allclose(np.sign(m[3]), [-1, 1, -1, 1])
    u_out, omega = np.zeros(4), np.zeros(4)
    wr = apply_mixer(np.array([F450.hover_thrust_N, 0, 0, 0.05]), m, np.linalg.inv(m),
                     F450.rotor_speed_max_radps, False, u_out, omega)
    assert wr < 0  # a positive yaw torque on the body: rotor momentum goes the other way


def test_mixer_limits_clip_rotor_speed_and_thrust():
    m = mixer_matrix(F450)
    inv = np.linalg.inv(m)
    u_out, omega = np.zeros(4), np.zeros(4)
    apply_mixer(np.array([80.0, 0, 0, 0]), m, inv, F450.rotor_speed_max_radps, True, u_out,
                omega)
    np.testing.assert_allclose(omega, F450.rotor_speed_max_radps)
    assert u_out[0] == pytest.approx(4 * F450.thrust_coeff * F450.rotor_speed_max_radps**2)


def test_plant_record_switches_modeling_uncertainty_off():
    on = F450.plant_record()
    assert on["rotor_inertia_kgm2"] > 0 and np.all(on["drag_Ns_per_m"] > 0)
    p = F450.plant_record(drag=False, gyroscopic=False, friction=False)
    assert p["rotor_inertia_kgm2"] == 0 and np.all(p["drag_Ns_per_m"] == 0)
    assert np.all(p["friction_Nms2"] == 0)
    assert p["mass_kg"] == F450.mass_kg and p["gravity_mps2"] == F450.gravity_mps2


@pytest.mark.parametrize("field,value", [("mass_kg", 0.0), ("arm_length_m", -1.0),
                                         ("inertia_kgm2", [0.1, 0.0, 0.1])])
def test_invalid_parameters_rejected(field, value):
    with pytest.raises(ValueError, match="must be positive"):
        F450.with_overrides(**{field: value})


def test_unknown_override_rejected():
    with pytest.raises(ValueError, match="unknown vehicle parameter"):
        F450.with_overrides(wingspan=1.0)


def test_mixer_limits_keep_torque_priority():
    m = mixer_matrix(F450)
    inv = np.linalg.inv(m)
    u_out, omega = np.zeros(4), np.zeros(4)
    # too much thrust with a moderate roll torque: thrust is cut, the torque is kept
    apply_mixer(np.array([50.0, 0.5, 0.0, 0.0]), m, inv, F450.rotor_speed_max_radps, True,
                u_out, omega)
    assert np.all(omega <= F450.rotor_speed_max_radps + 1e-9) and np.all(omega >= 0)
    assert u_out[1] == pytest.approx(0.5) and u_out[0] < 36.0
    # a torque beyond the whole speed range is scaled down, its direction kept
    apply_mixer(np.array([18.0, 50.0, 0.0, 0.0]), m, inv, F450.rotor_speed_max_radps, True,
                u_out, omega)
    assert 0 < u_out[1] < 50.0 and abs(u_out[2]) < 1e-9
    assert omega.max() == pytest.approx(F450.rotor_speed_max_radps) and omega.min() == 0


@pytest.mark.parametrize("u", [(10.0, 2.0, 0.0, 0.0), (10.0, -2.8, 1.0, 0.05),
                               (30.0, 0.0, 3.0, 0.0), (50.0, 0.5, 0.0, 0.0)])
def test_mixer_limits_with_thrust_priority_keep_the_thrust(u):
    m = mixer_matrix(F450)
    inv = np.linalg.inv(m)
    top = 4 * F450.thrust_coeff * F450.rotor_speed_max_radps**2  # 36 N
    airmode, kept = (np.zeros(4), np.zeros(4)), (np.zeros(4), np.zeros(4))
    apply_mixer(np.array(u), m, inv, F450.rotor_speed_max_radps, TORQUE_PRIORITY, *airmode)
    apply_mixer(np.array(u), m, inv, F450.rotor_speed_max_radps, THRUST_PRIORITY, *kept)
    u_out, omega = kept
    assert np.all(omega <= F450.rotor_speed_max_radps * (1 + 1e-12)) and np.all(omega >= 0)
    assert u_out[0] == pytest.approx(min(u[0], top), rel=1e-12)  # the thrust as commanded
    # the torques scaled down together, in their direction
    given = np.array(u[1:])
    k = u_out[1:][given != 0] / given[given != 0]
    assert np.all(k >= -1e-12) and np.all(k <= 1 + 1e-12) and np.ptp(k) < 1e-9
    if u[0] == 10.0:  # where the torques do not fit, torque priority raises the thrust
        assert airmode[0][0] > u[0] + 2.0
