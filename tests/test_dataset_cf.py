"""timeseries.nc follows the CF conventions: units that UDUNITS parses, long names, frames,
provenance, integer agents, a sparse edge list, compression."""

import numpy as np
import pytest
import xarray as xr

import quadswarm as qs
from quadswarm.graph import grid_graph, grid_offsets

cf_units = pytest.importorskip("cf_units")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("cf")
    result = qs.run("paper-s2", duration_s=2.0)
    qs.write_run(result, out, plots=False)
    with xr.open_dataset(out / "timeseries.nc") as ds:
        return result, ds.load(), out / "timeseries.nc"


def test_every_variable_has_a_long_name_and_udunits_units(written):
    _, ds, _ = written
    for name, var in ds.variables.items():
        assert var.attrs.get("long_name"), name
        if var.dtype.kind in "fiu":  # numeric: a unit UDUNITS parses (labels have none)
            unit = var.attrs.get("units")
            assert unit is not None, name
            cf_units.Unit(unit)  # raises ValueError for "N | N m"
    assert cf_units.Unit(ds.thrust.units).is_convertible(cf_units.Unit("kg m s-2"))
    assert cf_units.Unit(ds.torque.units).is_convertible(cf_units.Unit("kg m2 s-2"))
    assert cf_units.Unit(ds.velocity.units) == cf_units.Unit("m/s")


def test_global_attributes_name_conventions_frames_and_provenance(written):
    result, ds, _ = written
    assert ds.attrs["Conventions"] == "CF-1.10"
    for key in ("title", "history", "source", "references", "world_frame", "body_frame",
                "euler_convention", "source_revision"):
        assert ds.attrs.get(key), key
    assert qs.__version__ in ds.attrs["source"]
    assert ds.attrs["source_revision"] in ds.attrs["source"]
    assert "paper-s2" in ds.attrs["title"] and "ZYX" in ds.attrs["euler_convention"]
    assert ds.attrs["scenario_yaml"] == result.dataset.attrs["scenario_yaml"]


def test_the_time_coordinate_is_cf_time_without_missing_values(written):
    netCDF4 = pytest.importorskip("netCDF4")
    _, ds, path = written
    assert ds.time.attrs["standard_name"] == "time" and ds.time.attrs["axis"] == "T"
    with netCDF4.Dataset(path) as raw:  # CF 2.5.1: a coordinate variable has no _FillValue
        floats = [v for v in raw.variables.values()
                  if v.name in raw.dimensions and np.dtype(v.dtype).kind == "f"]
        assert floats and not [v.name for v in floats if "_FillValue" in v.ncattrs()]


def test_integer_agents_and_separate_thrust_and_torque(written):
    result, ds, _ = written
    assert ds.agent.dtype.kind == "i" and list(ds.agent.values) == [1, 2, 3]
    assert ds.position.sel(agent=2).sizes == {"time": ds.sizes["time"], "axis": 3}
    assert ds.thrust.dims == ("time", "agent") and ds.torque.dims == ("time", "agent", "angle")
    assert float(ds.thrust.isel(time=0).min()) > 0
    assert "control" not in ds and "adjacency" not in ds
    np.testing.assert_array_equal(ds.position.values, result.dataset.position.values)  # lossless


def test_sparse_edge_list_gives_back_the_adjacency(written):
    result, ds, _ = written
    setup = qs.build_setup(result.scenario)
    a = np.zeros((3, 3))
    a[ds.edge_receiver.values - 1, ds.edge_sender.values - 1] = ds.edge_weight.values
    np.testing.assert_array_equal(a, setup.formation.adjacency)
    assert ds.sizes["edge"] == np.count_nonzero(setup.formation.adjacency)


def test_variables_are_compressed(written):
    _, _, path = written
    with xr.open_dataset(path) as ds:
        for name in ("position", "thrust", "torque", "formation_error"):
            enc = ds[name].encoding
            assert enc.get("zlib") or enc.get("compression") == "zlib", name


def test_large_graph_stores_edges_not_a_dense_matrix():
    from quadswarm.graph import Formation
    from quadswarm.results import build_dataset

    n, t = 900, 2
    pinning = np.zeros(n)
    pinning[0] = 1.0
    f = Formation(grid_graph(n), pinning, grid_offsets(n, 1.0))
    ds = build_dataset(
        time_s=np.arange(t, dtype=float), state=np.zeros((t, n, 12)), control=np.zeros((t, n, 4)),
        desired_attitude=np.zeros((t, n, 3)), rotor_speed=np.zeros((t, n, 4)),
        wind_mps=np.zeros((t, n, 3)), leader_position_m=np.zeros((t, 3)),
        leader_velocity_mps=np.zeros((t, 3)), controller_state=np.zeros((t, n, 0)),
        controller_var_names=[], formation=f, attrs={})
    assert ds.sizes["edge"] == np.count_nonzero(f.adjacency) < n * n / 100
    assert all(ds[v].size < n * n / 10 for v in ds.data_vars if "time" not in ds[v].dims)


def test_every_name_is_documented(written):
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "timeseries.md").read_text()
    _, ds, _ = written
    missing = [n for n in [*ds.variables, *ds.dims] if f"`{n}`" not in doc]
    assert not missing, f"not in docs/timeseries.md: {missing}"


def test_the_imperfections_variables_are_cf_and_documented(tmp_path):
    from pathlib import Path

    sc = qs.load_scenario("paper-s2").with_changes(
        duration_s=1.0, network={"loss": {"model": "bernoulli", "rate": 0.2}},
        sensors={"position": {"sigma": 0.01}},
        faults={"rotors": [{"agent": 1, "rotor": 1, "from_s": 0.5, "effectiveness": 0.8}],
                "agents_lost": [{"agent": 3, "at_s": 0.5}]},
        ground={"height_m": 0.0})
    qs.write_run(qs.run(sc), tmp_path, plots=False)
    doc = (Path(__file__).resolve().parents[1] / "docs" / "timeseries.md").read_text()
    with xr.open_dataset(tmp_path / "timeseries.nc") as ds:
        new = ["measured_position", "measured_velocity", "measured_attitude",
               "measured_attitude_rate", "packet_age", "edge_weight_active", "pinning_active",
               "agent_active", "loss_time", "rotor_effectiveness", "ground_contact",
               "ground_impact_speed"]
        assert set(new) <= set(ds.data_vars)
        for name in new:
            assert ds[name].attrs["long_name"] and f"`{name}`" in doc, name
            cf_units.Unit(ds[name].attrs["units"])
        assert ds.packet_age.dtype.kind == "i" and ds.agent_active.dtype.kind == "i"
        assert np.isnan(ds.loss_time.values[0]) and ds.loss_time.values[2] == 0.5
