"""Result containers: the xarray dataset of a run, provenance, and atomic file writing.

The dataset layout is documented in ``docs/timeseries.md``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .graph import Formation

AXES = ("x", "y", "z")
ANGLES = ("phi", "theta", "psi")
CONTROLS = ("thrust", "tau_phi", "tau_theta", "tau_psi")


def package_version() -> str:
    """Installed quadswarm version (``0+unknown`` when run from a bare source tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("quadswarm")
    except PackageNotFoundError:
        return "0+unknown"


def build_dataset(
    *,
    time_s: np.ndarray,
    state: np.ndarray,
    control: np.ndarray,
    desired_attitude: np.ndarray,
    rotor_speed: np.ndarray,
    wind_mps: np.ndarray,
    leader_position_m: np.ndarray,
    leader_velocity_mps: np.ndarray,
    controller_state: np.ndarray,
    controller_var_names: Sequence[str],
    formation: Formation,
    attrs: Mapping[str, Any],
) -> xr.Dataset:
    """Assemble the run dataset from recorded arrays (layout of ``docs/timeseries.md``).

    Parameters
    ----------
    time_s : (T,) array
        Recording instants [s].
    state : (T, N, 12) array
        Plant states ``[ξ, ν, η, η̇]`` per agent (SI units, rad).
    control : (T, N, 4) array
        Applied inputs ``[u_z, u_φ, u_θ, u_ψ]`` [N, N m].
    desired_attitude : (T, N, 3) array
        ``η^d`` from eq 33 [rad].
    rotor_speed : (T, N, 4) array
        Rotor speeds [rad/s].
    wind_mps : (T, N, 3) array
        Total wind at each agent [m/s].
    leader_position_m, leader_velocity_mps : (T, 3) arrays
        Leader ξ_0 [m] and ν_0 [m/s].
    controller_state : (T, N, K) array
        Recorded controller states named by ``controller_var_names``.
    formation : Formation
        Graph and offsets; gives the formation and consensus errors (eq 18).
    attrs : mapping
        Provenance attributes (strings and numbers).
    """
    agents = [str(i + 1) for i in range(formation.n_agents)]
    err = state[:, :, 0:3] - leader_position_m[:, None, :] - formation.offsets_m[None]
    # eq 18 stacked over agents (eq 19): e1 = (L + B) e, per axis.
    consensus = np.einsum("ij,tjk->tik", formation.laplacian + formation.leader_matrix, err)
    tad = ("time", "agent", "axis")
    tan = ("time", "agent", "angle")
    ds = xr.Dataset(
        {
            "position": (tad, state[:, :, 0:3], {"units": "m"}),
            "velocity": (tad, state[:, :, 3:6], {"units": "m/s"}),
            "attitude": (tan, state[:, :, 6:9], {"units": "rad"}),
            "attitude_rate": (tan, state[:, :, 9:12], {"units": "rad/s"}),
            "desired_attitude": (tan, desired_attitude, {"units": "rad"}),
            "control": (("time", "agent", "input"), control, {"units": "N | N m"}),
            "rotor_speed": (("time", "agent", "rotor"), rotor_speed, {"units": "rad/s"}),
            "formation_error": (tad, err, {"units": "m", "long_name": "xi_i - xi_0 - delta_i0"}),
            "consensus_error": (tad, consensus, {"units": "m", "long_name": "eq 18"}),
            "leader_position": (("time", "axis"), leader_position_m, {"units": "m"}),
            "leader_velocity": (("time", "axis"), leader_velocity_mps, {"units": "m/s"}),
            "wind": (tad, wind_mps, {"units": "m/s"}),
            "controller_state": (("time", "agent", "controller_var"), controller_state),
            "formation_offset": (("agent", "axis"), formation.offsets_m, {"units": "m"}),
            "adjacency": (("agent", "agent_j"), formation.adjacency),
            "pinning": (("agent",), formation.pinning),
        },
        coords={
            "time": ("time", time_s, {"units": "s"}),
            "agent": agents,
            "agent_j": agents,
            "axis": list(AXES),
            "angle": list(ANGLES),
            "input": list(CONTROLS),
            "rotor": [1, 2, 3, 4],
            "controller_var": np.array(list(controller_var_names), dtype=str),
        },
        attrs={"created_utc": datetime.now(UTC).isoformat(timespec="seconds"), **attrs},
    )
    return ds


# --- atomic files ---------------------------------------------------------------------------


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; move it onto ``target`` only on success.

    A crash or exception leaves ``target`` untouched (old content or absent), never half written.
    """
    target = Path(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp_path, target)
    finally:
        tmp_path.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_netcdf(ds: xr.Dataset, target: str | os.PathLike[str]) -> Path:
    """Write ``ds`` to NetCDF atomically."""
    with atomic_path(target) as tmp:
        ds.to_netcdf(tmp)
    return Path(target)


def write_json(data: Any, target: str | os.PathLike[str]) -> Path:
    """Write strict JSON (NaN/Inf become ``null``) atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(json.dumps(_json_safe(data), indent=2) + "\n")
    return Path(target)


def write_text(text: str, target: str | os.PathLike[str]) -> Path:
    """Write a text file atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text)
    return Path(target)


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
