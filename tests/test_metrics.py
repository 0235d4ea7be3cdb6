"""Tests of quadswarm.metrics against signals and datasets with known answers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.optimize import brentq

from quadswarm import graph
from quadswarm.metrics import (
    METRICS_SCHEMA_VERSION,
    Metrics,
    compute_metrics,
    metrics_json_schema,
    rmse,
    settling_time,
    total_variation_rate,
)
from quadswarm.results import build_dataset

DT = 0.01


def grid(t_end: float, dt: float = DT) -> np.ndarray:
    return np.arange(int(round(t_end / dt)) + 1) * dt


def next_grid_time(t_cross: float, dt: float = DT) -> float:
    """First grid instant at or after ``t_cross`` (the crossing lies strictly between samples)."""
    return math.ceil(t_cross / dt) * dt


# --- settling_time --------------------------------------------------------------------------


def test_settling_exponential_decay():
    t = grid(10.0)
    tau = 1.3
    e = 2.0 * np.exp(-t / tau)
    expected = next_grid_time(tau * math.log(1 / 0.025))
    assert settling_time(t, e) == pytest.approx(expected, abs=1e-9)
    assert settling_time(t, -e) == pytest.approx(expected, abs=1e-9)  # sign does not matter


def test_settling_measured_from_first_sample():
    t = grid(10.0)
    e = np.exp(-t)
    assert settling_time(t + 5.0, e) == pytest.approx(settling_time(t, e), abs=1e-9)


def test_settling_zero_initial_error_uses_floor():
    t = grid(6.0)
    e = 0.5 * np.exp(-((t - 2.0) ** 2) / (2 * 0.2**2))  # bump from ~0 back to ~0
    half_width = 0.2 * math.sqrt(2 * math.log(0.5 / 0.01))  # where the bump equals the floor
    assert settling_time(t, e) == pytest.approx(next_grid_time(2.0 + half_width), abs=1e-9)
    # a larger floor settles earlier
    half_width_big = 0.2 * math.sqrt(2 * math.log(0.5 / 0.1))
    got = settling_time(t, e, abs_floor=0.1)
    assert got == pytest.approx(next_grid_time(2.0 + half_width_big), abs=1e-9)


def test_settling_floor_dominates_small_relative_band():
    t = grid(10.0)
    e = 0.1 * np.exp(-t)  # 2.5 % of 0.1 m = 2.5 mm < 1 cm floor
    assert settling_time(t, e) == pytest.approx(next_grid_time(math.log(0.1 / 0.01)), abs=1e-9)
    expected_no_floor = next_grid_time(math.log(1 / 0.025))
    assert settling_time(t, e, abs_floor=0.0) == pytest.approx(expected_no_floor, abs=1e-9)


def test_settling_never_settles():
    t = grid(10.0)
    assert settling_time(t, np.cos(2 * np.pi * t)) is None  # constant amplitude
    assert settling_time(t, np.ones_like(t)) is None  # constant offset: 100 % of e(0)
    assert settling_time(t, np.exp(t)) is None


def test_settling_too_short_to_tell():
    t = grid(1.0)
    e = np.ones_like(t)
    e[-1] = 0.0  # enters the band only at the last sample
    assert settling_time(t, e) is None
    e[-2] = 0.0  # two samples inside: settles at the second-to-last instant
    assert settling_time(t, e) == pytest.approx(t[-2], abs=1e-12)
    assert settling_time(np.array([0.0]), np.array([0.0])) is None


def test_settling_inside_from_start():
    t = grid(5.0)
    assert settling_time(t, 0.005 * np.sin(t)) == 0.0
    assert settling_time(t, np.zeros_like(t)) == 0.0
    assert settling_time(t, 0.01 * np.ones_like(t)) == 0.0  # the band is closed


def test_settling_peak_reference():
    t = grid(20.0)
    e = 10.0 * t * np.exp(1.0 - t)  # starts at 0, peak 10 at t = 1
    t_peak = brentq(lambda s: 10.0 * s * math.exp(1.0 - s) - 0.25, 1.0, 20.0)
    t_initial = brentq(lambda s: 10.0 * s * math.exp(1.0 - s) - 0.01, 1.0, 20.0)
    assert settling_time(t, e, reference="peak") == pytest.approx(next_grid_time(t_peak), abs=1e-9)
    assert settling_time(t, e) == pytest.approx(next_grid_time(t_initial), abs=1e-9)


def test_settling_late_excursion():
    t = grid(12.0)
    e = np.exp(-t)
    e[800:850] += 0.5  # leaves the band on 8.00 s … 8.49 s
    assert settling_time(t, e) == pytest.approx(t[850], abs=1e-12)
    e[900] = np.nan  # NaN counts as outside
    assert settling_time(t, e) == pytest.approx(t[901], abs=1e-12)


def test_settling_rejects_bad_input():
    t = grid(1.0)
    with pytest.raises(ValueError):
        settling_time(t, np.zeros((t.size, 2)))
    with pytest.raises(ValueError):
        settling_time(t[::-1], np.zeros_like(t))
    with pytest.raises(ValueError):
        settling_time(t, np.zeros_like(t), reference="final")


# --- rmse and total variation ---------------------------------------------------------------


def test_rmse_known_values():
    assert rmse(np.full(50, -0.3)) == pytest.approx(0.3)
    t = np.arange(0.0, 10.0, 0.001)  # whole periods, endpoint excluded
    amplitude = 0.7
    assert rmse(amplitude * np.sin(2 * np.pi * t)) == pytest.approx(amplitude / math.sqrt(2))
    two = np.column_stack([np.full(10, 2.0), np.full(10, -1.0)])
    np.testing.assert_allclose(rmse(two, axis=0), [2.0, 1.0])
    np.testing.assert_allclose(rmse(two, axis=1), np.full(10, math.sqrt(2.5)))


def test_total_variation_rate_square_wave():
    t = grid(10.0)
    k = np.arange(t.size)
    u = np.where((k // 50) % 2 == 0, 1.5, -1.5)  # period 1 s, 20 flips of 3.0 in 10 s
    assert total_variation_rate(t, u) == pytest.approx(20 * 3.0 / 10.0)


def test_total_variation_rate_sine():
    t = grid(10.0, dt=0.001)  # peaks on the grid: TV is exactly 4 A per period
    amplitude, freq = 0.2, 1.0
    u = amplitude * np.sin(2 * np.pi * freq * t)
    assert total_variation_rate(t, u) == pytest.approx(4 * amplitude * freq, rel=1e-9)
    both = np.column_stack([u, np.ones_like(u)])
    np.testing.assert_allclose(total_variation_rate(t, both), [4 * amplitude * freq, 0.0])


# --- compute_metrics ------------------------------------------------------------------------

TOP_KEYS = {
    "schema_version", "scenario", "controller", "status", "message", "duration_s", "dt_s",
    "seed", "wall_time_s", "agents", "agents_lost",
    "settling_time_s", "settling_definition", "rmse_m", "rmse_after_transient_m", "transient_s",
    "adjacent_distance_m", "leader_distance_m", "peak", "chattering",
}  # fmt: skip


def leader_path(t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.cos(0.2 * t), np.sin(0.2 * t), 1.0 + 0.1 * t])


def make_dataset(formation, t, error, *, attitude=None, control=None, attrs=None):
    """Followers at ξ_0 + δ_i0 + error(t), with given attitude (T, N, 3) and control (T, N, 4)."""
    n_t, n = t.size, formation.n_agents
    leader = leader_path(t)
    state = np.zeros((n_t, n, 12))
    state[:, :, 0:3] = leader[:, None, :] + formation.offsets_m[None] + error
    if attitude is not None:
        state[:, :, 6:9] = attitude
    if control is None:
        control = np.zeros((n_t, n, 4))
        control[:, :, 0] = 1.2 * 9.81
    base = {"scenario": "synthetic", "controller": "abrinftsmc", "status": "ok",
            "message": "", "seed": 7, "dt_s": 0.001}  # fmt: skip
    return build_dataset(
        time_s=t,
        state=state,
        control=control,
        desired_attitude=np.zeros((n_t, n, 3)),
        rotor_speed=np.zeros((n_t, n, 4)),
        wind_mps=np.zeros((n_t, n, 3)),
        leader_position_m=leader,
        leader_velocity_mps=np.gradient(leader, t, axis=0),
        controller_state=np.zeros((n_t, n, 0)),
        controller_var_names=[],
        formation=formation,
        attrs={**base, **(attrs or {})},
    )


def decaying_error(t: np.ndarray, e0: np.ndarray) -> np.ndarray:
    """e0 (N, 3) · (1 − t)² before t = 1 s, exactly 0 after."""
    shape = np.clip(1.0 - t, 0.0, None) ** 2
    return shape[:, None, None] * e0[None]


def plain_json_types(obj) -> bool:
    if isinstance(obj, dict):
        return all(isinstance(k, str) and plain_json_types(v) for k, v in obj.items())
    if isinstance(obj, list):
        return all(plain_json_types(v) for v in obj)
    return obj is None or type(obj) in (str, int, float, bool)


@pytest.fixture
def triangle_metrics():
    formation = graph.paper_triangle()
    t = grid(5.0, dt=0.05)
    e0 = np.array([[1.0, -0.5, 0.0], [0.3, 0.2, -0.4], [-1.0, 0.0, 0.6]])
    error = decaying_error(t, e0)
    control = np.zeros((t.size, 3, 4))
    control[:, :, 0] = 11.0
    control[30, 1, 0] = 14.5  # peak thrust
    control[:, 2, 1] = np.where(np.arange(t.size) % 2 == 0, 0.1, -0.1)  # chattering tau_phi
    control[40, 0, 2] = -0.35  # peak |torque|
    attitude = np.zeros((t.size, 3, 3))
    attitude[10, 2, 0:2] = [0.2, -0.1]
    ds = make_dataset(formation, t, error, attitude=attitude, control=control)
    return t, e0, error, compute_metrics(ds, transient_s=2.0, wall_time_s=1.5)


def test_compute_metrics_schema(triangle_metrics):
    _, _, _, m = triangle_metrics
    assert set(m) == TOP_KEYS
    assert m["schema_version"] == METRICS_SCHEMA_VERSION
    Metrics.model_validate(m)  # the published model accepts what compute_metrics returns
    json.dumps(m, allow_nan=False)
    assert plain_json_types(m)
    assert (m["scenario"], m["controller"], m["status"]) == ("synthetic", "abrinftsmc", "ok")
    assert m["seed"] == 7 and type(m["seed"]) is int
    assert m["dt_s"] == 0.001 and m["wall_time_s"] == 1.5 and m["transient_s"] == 2.0
    assert m["duration_s"] == pytest.approx(5.0)
    agents = ["1", "2", "3"]
    for key in ("settling_time_s", "rmse_m", "rmse_after_transient_m"):
        assert list(m[key]) == agents
        assert all(list(m[key][a]) == ["x", "y", "z"] for a in agents)
    assert set(m["chattering"]) == {"definition", *agents}
    assert all(list(m["chattering"][a]) == ["thrust", "tau_phi", "tau_theta", "tau_psi"]
               for a in agents)  # fmt: skip
    assert set(m["peak"]) == {"thrust_N", "torque_Nm", "tilt_deg"}
    for key in ("adjacent_distance_m", "leader_distance_m"):
        assert {"target", "final", "max_abs_error_after_transient"} <= set(m[key])
    assert "0.025" in m["settling_definition"] and "0.01 m" in m["settling_definition"]


def test_compute_metrics_distances_in_formation(triangle_metrics):
    _, _, _, m = triangle_metrics
    adj = m["adjacent_distance_m"]
    assert adj["pairs"] == [["1", "2"], ["1", "3"], ["2", "3"]]
    assert adj["target"] == pytest.approx(3.0, abs=1e-12)
    np.testing.assert_allclose(adj["final"], [3.0, 3.0, 3.0], atol=1e-9)
    assert adj["max_abs_error_after_transient"] < 1e-9
    lead = m["leader_distance_m"]
    assert lead["target"] == pytest.approx(math.sqrt(3.0), abs=1e-12)
    assert "targets" not in lead  # all followers share the target
    np.testing.assert_allclose(lead["final"], [math.sqrt(3.0)] * 3, atol=1e-9)
    assert lead["max_abs_error_after_transient"] < 1e-9


def test_compute_metrics_errors(triangle_metrics):
    t, e0, error, m = triangle_metrics
    for a in range(3):
        for k, ax in enumerate("xyz"):
            expected = math.sqrt(np.mean(error[:, a, k] ** 2))
            assert m["rmse_m"][str(a + 1)][ax] == pytest.approx(expected, rel=1e-12)
            assert m["rmse_after_transient_m"][str(a + 1)][ax] < 1e-12
    # (1 − t)² ≤ 2.5 % from t = 1 − √0.025 on; the grid is 0.05 s
    t_settle = next_grid_time(1.0 - math.sqrt(0.025), 0.05)
    assert m["settling_time_s"]["1"]["x"] == pytest.approx(t_settle, abs=1e-9)
    assert m["settling_time_s"]["1"]["z"] == 0.0  # zero error throughout
    # agent 2, x: e0 = 0.3 m, 2.5 % of it is under the 1 cm floor: (1 − t)² ≤ 0.01 / 0.3
    t_floor = next_grid_time(1.0 - math.sqrt(0.01 / 0.3), 0.05)
    assert m["settling_time_s"]["2"]["x"] == pytest.approx(t_floor, abs=1e-9)


def test_compute_metrics_peaks_and_chattering(triangle_metrics):
    t, _, _, m = triangle_metrics
    assert m["peak"]["thrust_N"] == pytest.approx(14.5)
    assert m["peak"]["torque_Nm"] == pytest.approx(0.35)
    tilt = math.degrees(math.acos(math.cos(0.2) * math.cos(0.1)))
    assert m["peak"]["tilt_deg"] == pytest.approx(tilt)
    ch = m["chattering"]
    assert isinstance(ch["definition"], str)
    assert ch["2"]["thrust"] == pytest.approx(2 * 3.5 / 5.0)  # 11 → 14.5 → 11
    assert ch["3"]["tau_phi"] == pytest.approx((t.size - 1) * 0.2 / 5.0)
    assert ch["1"]["tau_theta"] == pytest.approx(2 * 0.35 / 5.0)
    assert ch["1"]["tau_psi"] == 0.0


def test_peak_tilt_known_angles():
    formation = graph.paper_triangle()
    t = grid(1.0, dt=0.1)
    attitude = np.zeros((t.size, 3, 3))
    attitude[:, :, 2] = 2.5  # yaw does not tilt
    attitude[4, 0, 0] = math.radians(30.0)  # pure roll: tilt 30°
    m = compute_metrics(make_dataset(formation, t, 0.0, attitude=attitude))
    assert m["peak"]["tilt_deg"] == pytest.approx(30.0)
    attitude[7, 1, 0:2] = [math.radians(-40.0), math.radians(50.0)]  # cos 40° cos 50°
    m = compute_metrics(make_dataset(formation, t, 0.0, attitude=attitude))
    expected = math.degrees(math.acos(math.cos(math.radians(40)) * math.cos(math.radians(50))))
    assert m["peak"]["tilt_deg"] == pytest.approx(expected)


def test_compute_metrics_no_sample_after_transient_gives_null():
    formation = graph.paper_triangle()
    t = grid(3.0, dt=0.05)
    m = compute_metrics(make_dataset(formation, t, 0.0), transient_s=20.0)
    assert all(v is None for a in m["rmse_after_transient_m"].values() for v in a.values())
    assert m["adjacent_distance_m"]["max_abs_error_after_transient"] is None
    assert m["leader_distance_m"]["max_abs_error_after_transient"] is None
    assert m["wall_time_s"] is None  # NaN default
    json.dumps(m, allow_nan=False)


def test_compute_metrics_diverged_run():
    formation = graph.paper_triangle()
    t = grid(1.23, dt=0.01)  # truncated at the last finite sample
    growth = np.exp(3.0 * t)[:, None, None] * np.array([0.0, 1.0, 0.0])[None, None, :]
    error = np.broadcast_to(growth, (t.size, 3, 3)).copy()
    error[:, 0] = 0.0
    msg = "agent 2 diverged at t = 1.24 s"
    ds = make_dataset(formation, t, error, attrs={"status": "diverged", "message": msg})
    m = compute_metrics(ds)
    json.dumps(m, allow_nan=False)
    assert plain_json_types(m) and set(m) == TOP_KEYS
    assert m["status"] == "diverged" and m["message"] == msg
    assert m["duration_s"] == pytest.approx(1.23)
    assert m["settling_time_s"]["2"]["y"] is None
    assert m["settling_time_s"]["1"]["y"] == 0.0
    assert m["rmse_m"]["2"]["y"] == pytest.approx(math.sqrt(np.mean(np.exp(6.0 * t))))
    assert m["adjacent_distance_m"]["max_abs_error_after_transient"] is None
    assert len(m["adjacent_distance_m"]["final"]) == 3


def test_compute_metrics_hexagon():
    offsets = graph.polygon_offsets(6, 2.0)
    formation = graph.Formation(graph.ring_graph(6), np.array([1.0, 0, 0, 0, 0, 0]), offsets)
    t = grid(4.0, dt=0.1)
    rng = np.random.default_rng(0)
    error = decaying_error(t, rng.normal(scale=0.5, size=(6, 3)))
    m = compute_metrics(make_dataset(formation, t, error), transient_s=2.0)
    adj = m["adjacent_distance_m"]
    assert len(adj["pairs"]) == 6 and len(adj["final"]) == 6
    assert adj["target"] == pytest.approx(2.0, abs=1e-12)
    np.testing.assert_allclose(adj["final"], 2.0, atol=1e-9)
    assert adj["max_abs_error_after_transient"] < 1e-9
    assert m["leader_distance_m"]["target"] == pytest.approx(2.0, abs=1e-12)
    assert list(m["rmse_m"]) == ["1", "2", "3", "4", "5", "6"]


def test_compute_metrics_different_leader_targets():
    offsets = graph.line_offsets(3, 1.5)  # |δ| = 1.5, 0, 1.5
    formation = graph.Formation(graph.chain_graph(3), np.array([1.0, 0.0, 0.0]), offsets)
    t = grid(2.0, dt=0.1)
    error = np.zeros((t.size, 3, 3))
    error[-1, 1, 0] = 0.2  # the centre follower ends 0.2 m off the leader
    m = compute_metrics(make_dataset(formation, t, error), transient_s=1.0)
    lead = m["leader_distance_m"]
    assert lead["target"] == pytest.approx(1.0)
    np.testing.assert_allclose(lead["targets"], [1.5, 0.0, 1.5])
    np.testing.assert_allclose(lead["final"], [1.5, 0.2, 1.5], atol=1e-12)
    assert lead["max_abs_error_after_transient"] == pytest.approx(0.2)


def test_compute_metrics_single_follower():
    formation = graph.Formation(np.zeros((1, 1)), np.array([1.0]), np.array([[1.0, 0.0, 0.0]]))
    t = grid(2.0, dt=0.1)
    m = compute_metrics(make_dataset(formation, t, 0.0), transient_s=1.0)
    adj = m["adjacent_distance_m"]
    assert adj["target"] is None and adj["final"] == []
    assert adj["max_abs_error_after_transient"] is None
    assert m["leader_distance_m"]["target"] == pytest.approx(1.0)
    json.dumps(m, allow_nan=False)


def test_compute_metrics_options_passed_through():
    formation = graph.paper_triangle()
    t = grid(5.0, dt=0.05)
    error = decaying_error(t, np.full((3, 3), 1.0))
    ds = make_dataset(formation, t, error)
    loose = compute_metrics(ds, band_fraction=0.25, abs_floor_m=0.0)
    t_loose = next_grid_time(1.0 - math.sqrt(0.25), 0.05)
    assert loose["settling_time_s"]["3"]["z"] == pytest.approx(t_loose, abs=1e-9)
    peak = compute_metrics(ds, reference="peak")
    assert "max_t" in peak["settling_definition"]
    assert peak["settling_time_s"]["1"]["x"] == compute_metrics(ds)["settling_time_s"]["1"]["x"]


def test_metrics_model_rejects_what_the_schema_does_not_allow(triangle_metrics):
    m = dict(triangle_metrics[3])
    with pytest.raises(ValidationError):
        Metrics.model_validate({**m, "unexpected_key": 1})
    with pytest.raises(ValidationError):
        Metrics.model_validate({k: v for k, v in m.items() if k != "schema_version"})


def test_shipped_json_schema_is_the_generated_one():
    shipped = Path(__file__).resolve().parents[1] / "docs" / "metrics.schema.json"
    assert json.loads(shipped.read_text()) == json.loads(json.dumps(metrics_json_schema())), (
        "docs/metrics.schema.json is stale: run python tools/metrics_schema.py")
    assert set(metrics_json_schema()["required"]) == TOP_KEYS


def test_consensus_error_is_eq_19_for_a_weighted_directed_graph():
    # the dataset's consensus error e1 = (L + B) e (eq 19, computed sparse) against the dense
    # product of the formation's own L and B, on a graph with unequal weights, one-way edges
    # and pinning on some agents only
    rng = np.random.default_rng(3)
    n = 7
    adjacency = np.where(rng.uniform(size=(n, n)) < 0.4, rng.uniform(0.2, 2.0, (n, n)), 0.0)
    np.fill_diagonal(adjacency, 0.0)
    pinning = np.where(np.arange(n) % 3 == 0, 1.5, 0.0)
    formation = graph.Formation(adjacency, pinning, rng.normal(size=(n, 3)))
    t = grid(1.0)
    error = rng.normal(size=(t.size, n, 3))
    ds = make_dataset(formation, t, error)
    want = np.matmul(formation.laplacian + formation.leader_matrix,
                     ds.formation_error.values)
    got = ds.consensus_error.values
    assert got.shape == (t.size, n, 3)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    assert np.abs(got).max() > 1.0  # not trivially zero
