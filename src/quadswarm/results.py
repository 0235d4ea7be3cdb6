"""Result containers: the xarray dataset of a run, provenance, atomic files and result
directories that are whole or clearly marked incomplete.

The dataset layout is documented in ``docs/timeseries.md``.

Files and directories: every file is written to a temporary sibling and moved into place
(:func:`atomic_path`); a result directory is filled as a temporary sibling and moved into place
as a whole at the end (:func:`staged_directory`). SIGINT and SIGTERM are held back while a
temporary is moved or removed, and whatever temporaries are left when the process ends
(an exception, an interrupt) are removed at exit, so none outlives its process (short of
SIGKILL: then a hidden ``.<name>.*.partial`` or ``.<name>.*.tmp`` sibling may remain). File-system
refusals are raised as :class:`quadswarm.errors.StorageError` with one line naming the path.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .errors import InputError, StorageError, deferred_signals, storage_error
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


# --- atomic files and staged directories -------------------------------------------------------

INCOMPLETE = "INCOMPLETE"
"""Name of the file that marks a result directory as incomplete (an interrupted run)."""

_LIVE: set[Path] = set()  # temporaries of this process, removed at exit if still there


def _remove(path: Path) -> None:
    with deferred_signals():
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        _LIVE.discard(path)


@atexit.register
def _remove_leftovers() -> None:
    for path in list(_LIVE):
        _remove(path)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; move it onto ``target`` only on success.

    A crash or exception leaves ``target`` untouched (old content or absent), never half written.

    Raises
    ------
    StorageError
        When the file system refuses (read-only, full, not a directory, permission).
    """
    target = Path(target)
    try:
        with deferred_signals():
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                       dir=target.parent)
            os.close(fd)
            tmp_path = Path(tmp)
            _LIVE.add(tmp_path)
    except OSError as exc:
        raise storage_error(exc, target) from None
    try:
        yield tmp_path
        with deferred_signals():
            os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
            os.replace(tmp_path, target)
    except StorageError:
        raise
    except OSError as exc:
        raise storage_error(exc, target) from None
    finally:
        _remove(tmp_path)


@contextlib.contextmanager
def staged_directory(target: str | os.PathLike[str], *, force: bool = False) -> Iterator[Path]:
    """Yield an empty temporary sibling of the directory ``target``; on success it replaces
    ``target`` as a whole.

    ``target`` must be absent or an empty directory, or ``force`` must be given (then the old
    directory is replaced as a whole: none of its files stays beside the new ones). These checks
    and the creation of the temporary sibling happen on entry, before any work, so a read-only
    or full disk or a parent that is a file is reported at once.

    Outcomes: the block ends normally: the staged directory becomes ``target`` (a symbolic
    link to a directory stays: its destination is replaced). It raises
    :class:`KeyboardInterrupt` (SIGINT, or SIGTERM turned into one by the command line) after
    writing something: what was written becomes ``target``, marked with an
    :data:`INCOMPLETE` file (:func:`mark_incomplete`), and the interrupt goes on. It raises
    anything else, or is interrupted before writing anything: the staged directory is removed
    and ``target`` is left as it was.

    Raises
    ------
    InputError
        ``target`` exists and is not a directory, is not empty (without ``force``), or holds the
        current directory.
    StorageError
        The temporary sibling cannot be created or moved into place.
    """
    target = _check_target(Path(target), force)
    try:
        _make_parents(target)
        with deferred_signals():
            stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial",
                                          dir=target.parent))
            _LIVE.add(stage)
    except OSError as exc:
        raise storage_error(exc, target, "create") from None
    try:
        try:
            yield stage
        except KeyboardInterrupt:
            if any(stage.iterdir()):
                mark_incomplete(stage, "interrupted before the end; what was computed is here")
                _commit(stage, target)
            raise
        except StorageError as exc:  # name the file as the user knows it, not the temporary
            raise StorageError(exc.errno, str(exc).replace(str(stage), str(target)),
                               str(exc.filename).replace(str(stage), str(target))) from None
        _commit(stage, target)
    finally:
        _remove(stage)


def _check_target(target: Path, force: bool) -> Path:
    if target.is_symlink() and target.is_dir():
        target = target.resolve()
    if target.exists() and not target.is_dir():
        raise InputError(f"output path {target} exists and is not a directory")
    try:
        occupied = target.is_dir() and any(target.iterdir())
    except OSError as exc:
        raise storage_error(exc, target, "read") from None
    if occupied and not force:
        raise InputError(f"output directory {target} already exists and is not empty (use "
                         "--force to replace it as a whole)")
    if occupied and Path.cwd().resolve().is_relative_to(target.resolve()):
        raise InputError(f"output directory {target} holds the current directory: it cannot "
                         "be replaced; choose another output directory")
    return target


def _make_parents(target: Path) -> None:
    """Create the parents of ``target``; an existing one that is a file is an ``ENOTDIR``."""
    for parent in target.parents:
        if parent.exists() or parent.is_symlink():
            if not parent.is_dir():
                raise OSError(errno.ENOTDIR, f"{parent} is a file", str(target))
            break
    target.parent.mkdir(parents=True, exist_ok=True)


def _commit(stage: Path, target: Path) -> None:
    """Move ``stage`` onto ``target``; an old ``target`` is moved aside first, then removed."""
    try:
        with deferred_signals():
            os.chmod(stage, 0o777 & ~_umask())  # mkdtemp makes 0700
            old = None
            if target.is_dir() and any(target.iterdir()):
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old",
                                            dir=target.parent))
                _LIVE.add(old)
                os.replace(target, old)  # onto the empty placeholder
            os.replace(stage, target)  # replaces an empty target directory
            _LIVE.discard(stage)
    except OSError as exc:
        raise storage_error(exc, target, "move into place") from None
    if old is not None:
        _remove(old)


def mark_incomplete(directory: str | os.PathLike[str], reason: str) -> Path:
    """Mark a result directory incomplete: an :data:`INCOMPLETE` file saying why."""
    return write_text(f"incomplete: {reason}\n", Path(directory) / INCOMPLETE)


def is_incomplete(directory: str | os.PathLike[str]) -> bool:
    """True when ``directory`` is marked incomplete (:func:`mark_incomplete`)."""
    return (Path(directory) / INCOMPLETE).is_file()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_netcdf(ds: xr.Dataset, target: str | os.PathLike[str]) -> Path:
    """Write ``ds`` to NetCDF atomically."""
    with atomic_path(target) as tmp:
        try:
            ds.to_netcdf(tmp)
        except RuntimeError as exc:  # the netCDF library says "HDF error" for a full disk
            free = shutil.disk_usage(tmp.parent).free
            code = errno.ENOSPC if free < ds.nbytes + 2**20 else errno.EIO
            raise storage_error(OSError(code, str(exc)), target) from None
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
