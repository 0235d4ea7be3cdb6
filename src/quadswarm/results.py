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
import functools
import json
import math
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse
import xarray as xr

from .errors import InputError, StorageError, deferred_signals, storage_error
from .graph import Formation

AXES = ("x", "y", "z")
ANGLES = ("phi", "theta", "psi")
CONTROLS = ("thrust", "tau_phi", "tau_theta", "tau_psi")


CONVENTIONS = "CF-1.10"
"""The metadata conventions ``timeseries.nc`` follows."""

FRAMES = {
    "world_frame": "inertial world frame: x and y horizontal, z up (against gravity), metres",
    "body_frame": "body frame of each quadcopter: x forward, y left, z up (along the thrust)",
    "euler_convention": "ZYX (yaw-pitch-roll) Euler angles: body-to-world rotation "
                        "R = Rz(psi) Ry(theta) Rx(phi) (eq 9); phi roll, theta pitch, psi yaw",
    "rotor_layout": "X configuration: rotor 1 front-right, 2 front-left, 3 rear-left, "
                    "4 rear-right; rotors 1 and 3 spin about body +z, 2 and 4 about -z",
}
"""Global attributes that fix the frames and the attitude convention of a run dataset."""

# (name, dims, unit (UDUNITS), long_name) of every data variable, in dataset order
_TAD, _TAN = ("time", "agent", "axis"), ("time", "agent", "angle")
_VARIABLES = (
    ("position", _TAD, "m", "follower position xi_i in the world frame"),
    ("velocity", _TAD, "m s-1", "follower velocity nu_i in the world frame"),
    ("attitude", _TAN, "rad", "follower Euler angles eta_i (roll, pitch, yaw)"),
    ("attitude_rate", _TAN, "rad s-1", "time derivative of the follower Euler angles"),
    ("desired_attitude", _TAN, "rad", "desired Euler angles eta_i^d (eq 33, before the command "
                                      "filter)"),
    ("thrust", ("time", "agent"), "N", "total rotor thrust u_z applied along body z"),
    ("torque", _TAN, "N m", "body torques u_phi, u_theta, u_psi applied to the roll, pitch and "
                            "yaw channels"),
    ("rotor_speed", ("time", "agent", "rotor"), "rad s-1", "rotor angular speed Omega_k from "
                                                          "the inverted mixer (eq 10)"),
    ("formation_error", _TAD, "m", "formation error e_i = xi_i - xi_0 - delta_i0"),
    ("consensus_error", _TAD, "m", "local consensus error e^xi_i,1 (eq 18)"),
    ("leader_position", ("time", "axis"), "m", "virtual leader position xi_0"),
    ("leader_velocity", ("time", "axis"), "m s-1", "virtual leader velocity nu_0"),
    ("wind", _TAD, "m s-1", "total wind velocity at the follower (mean wind plus turbulence)"),
    ("controller_state", ("time", "agent", "controller_var"), "1",
     "recorded controller states (controller-defined, see controller_var)"),
    ("formation_offset", ("agent", "axis"), "m", "desired offset delta_i0 of the follower from "
                                                 "the leader"),
    ("pinning", ("agent",), "1", "pinning gain b_i (the follower receives the leader's state "
                                 "when b_i > 0)"),
    ("edge_receiver", ("edge",), "1", "agent index i of the follower that receives the state "
                                      "over this edge"),
    ("edge_sender", ("edge",), "1", "agent index j of the follower whose state is sent over "
                                    "this edge"),
    ("edge_weight", ("edge",), "1", "adjacency weight a_ij of the edge (sender j to receiver "
                                    "i; with a schedule of graphs: at t = 0, 0 if absent)"),
)
_TE = ("time", "edge")
_OPTIONAL = (
    ("measured_position", _TAD, "m", "follower position as its controller measures it "
                                     "(truth plus sensor bias and noise)"),
    ("measured_velocity", _TAD, "m s-1", "follower velocity as its controller measures it"),
    ("measured_attitude", _TAN, "rad", "follower Euler angles as its controller measures them"),
    ("measured_attitude_rate", _TAN, "rad s-1", "Euler angle rates as the controller measures "
                                                "them"),
    ("packet_age", _TE, "1", "age of the packet the receiver holds on this edge, in control "
                             "periods since it was sent"),
    ("edge_weight_active", _TE, "1", "adjacency weight a_ij in effect (0: edge absent, down, "
                                     "or from a lost sender)"),
    ("pinning_active", ("time", "agent"), "1", "pinning gain b_i in effect"),
    ("agent_active", ("time", "agent"), "1", "1 while the follower is controlled, 0 once it "
                                             "is lost"),
    ("loss_time", ("agent",), "s", "time from which the follower is lost (NaN: never)"),
    ("rotor_effectiveness", ("time", "agent", "rotor"), "1",
     "rotor effectiveness eta (thrust and reaction torque per rotor speed squared, 1: healthy)"),
    ("ground_contact", ("time", "agent"), "1", "1 while the follower rests on the ground plane"),
    ("ground_impact_speed", ("agent",), "m s-1", "largest vertical speed of the follower at a "
                                                 "touchdown on the ground plane"),
)
"""The variables of the imperfections (``docs/faults.md``), present when they are on."""
_COORDS = {
    "time": ("s", "time since the start of the simulation"),
    "agent": ("1", "follower index (1-based, in the order of the scenario file)"),
    "axis": (None, "world axis"),
    "angle": (None, "Euler angle"),
    "rotor": ("1", "rotor index (1 front-right, 2 front-left, 3 rear-left, 4 rear-right)"),
    "controller_var": (None, "name of the recorded controller state"),
}
COMPRESSION = {"zlib": True, "complevel": 4, "shuffle": True}
"""NetCDF encoding of every data variable (lossless)."""


@functools.cache
def package_version() -> str:
    """Installed quadswarm version (``0+unknown`` when run from a bare source tree); read
    once per process (the package metadata is parsed from disk)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("quadswarm")
    except PackageNotFoundError:
        return "0+unknown"


@functools.cache
def source_revision() -> str:
    """``git describe --always --dirty`` of the source tree, or ``"unknown"`` outside a checkout.

    Asked once per process: an edit of the source during the process is not seen.
    """
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return "unknown"
    try:
        out = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty",
                              "--tags"], capture_output=True, text=True, timeout=5, check=True)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def stacked_consensus_error(formation: Formation, err: np.ndarray) -> np.ndarray:
    """Eq 18 stacked over agents (eq 19): e1 = (L + B) e at every sample, per axis, for the
    formation errors ``err`` (T, N, 3) [m].

    L + B as a sparse matrix (its N diagonal entries d_i + b_i and one −a_ij per edge), so
    that the cost is linear in samples × (agents + edges): the dense (N, N) product took
    1.2 s for 1000 agents and 101 samples, about a quarter of that run's time in its loop."""
    n = formation.n_agents
    receiver, sender = np.nonzero(formation.adjacency)
    diagonal = formation.adjacency.sum(axis=1) + formation.pinning
    agents = np.arange(n)
    matrix = scipy.sparse.csr_array(
        (np.concatenate([diagonal, -formation.adjacency[receiver, sender]]),
         (np.concatenate([agents, receiver]), np.concatenate([agents, sender]))), shape=(n, n))
    by_agent = np.ascontiguousarray(err.transpose(1, 0, 2)).reshape(n, -1)
    product = (matrix @ by_agent).reshape(n, err.shape[0], err.shape[2])
    return np.ascontiguousarray(product.transpose(1, 0, 2))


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
    controller_var_units: Sequence[str] | None = None,
    measured_state: np.ndarray | None = None,
    edges: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    packet_age: np.ndarray | None = None,
    edge_weight_active: np.ndarray | None = None,
    pinning_active: np.ndarray | None = None,
    agent_active: np.ndarray | None = None,
    loss_time_s: np.ndarray | None = None,
    rotor_effectiveness: np.ndarray | None = None,
    ground_contact: np.ndarray | None = None,
    ground_impact_speed_mps: np.ndarray | None = None,
) -> xr.Dataset:
    """Assemble the CF-1.10 run dataset from recorded arrays (layout of ``docs/timeseries.md``).

    Parameters
    ----------
    time_s : (T,) array
        Recording instants [s].
    state : (T, N, 12) array
        Plant states ``[ξ, ν, η, η̇]`` per agent (SI units, rad).
    control : (T, N, 4) array
        Applied inputs ``[u_z, u_φ, u_θ, u_ψ]`` [N, N m]; stored as ``thrust`` and ``torque``.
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
        Graph and offsets; gives the formation and consensus errors (eq 18) and the edge list.
    attrs : mapping
        Provenance attributes (strings and numbers); ``scenario`` and ``controller`` name the
        title.
    controller_var_units : sequence of str, optional
        UDUNITS unit of each recorded controller state, stored as the coordinate
        ``controller_var_units``; without it the states are marked controller-defined.

    Other Parameters
    ----------------
    measured_state : (T, N, 12) array, optional
        What the controllers measured (``measured_position`` … ``measured_attitude_rate``).
    edges : (receivers, senders, weights), optional
        The edge list (0-based agents, (E,) each) when it is not the formation's (a schedule
        of graphs: the union of their edges, weights at t = 0).
    packet_age, edge_weight_active : (T, E) arrays, optional
        Age [control periods] of the packet held on each edge and a_ij in effect.
    pinning_active : (T, N) array, optional
        b_i in effect. With ``edge_weight_active`` it gives the consensus error.
    agent_active : (T, N) array, optional
        1 controlled, 0 lost; ``loss_time_s`` (N,) the loss times [s] (NaN: never).
    rotor_effectiveness : (T, N, 4) array, optional
        Rotor effectiveness η.
    ground_contact : (T, N) array, optional
        1 while on the ground; ``ground_impact_speed_mps`` (N,) the largest touchdown speed.
    """
    n = formation.n_agents
    err = state[:, :, 0:3] - leader_position_m[:, None, :] - formation.offsets_m[None]
    if edges is None:
        receiver, sender = np.nonzero(formation.adjacency)
        weight = formation.adjacency[receiver, sender]
    else:
        receiver, sender, weight = (np.asarray(v) for v in edges)
    if edge_weight_active is None:
        consensus = stacked_consensus_error(formation, err)
    else:  # the same with the weights in effect at each instant
        consensus = pinning_active[:, :, None] * err
        np.add.at(consensus, (slice(None), receiver), edge_weight_active[:, :, None]
                  * (err[:, receiver] - err[:, sender]))
    values = {
        "position": state[:, :, 0:3], "velocity": state[:, :, 3:6],
        "attitude": state[:, :, 6:9], "attitude_rate": state[:, :, 9:12],
        "desired_attitude": desired_attitude, "thrust": control[:, :, 0],
        "torque": control[:, :, 1:4], "rotor_speed": rotor_speed, "formation_error": err,
        "consensus_error": consensus, "leader_position": leader_position_m,
        "leader_velocity": leader_velocity_mps, "wind": wind_mps,
        "controller_state": controller_state, "formation_offset": formation.offsets_m,
        "pinning": formation.pinning, "edge_receiver": (receiver + 1).astype(np.int32),
        "edge_sender": (sender + 1).astype(np.int32),
        "edge_weight": weight,
    }
    data = {name: (dims, values[name], {"long_name": long_name, "units": unit})
            for name, dims, unit, long_name in _VARIABLES}
    optional = {
        "packet_age": packet_age, "edge_weight_active": edge_weight_active,
        "pinning_active": pinning_active, "agent_active": agent_active,
        "loss_time": loss_time_s, "rotor_effectiveness": rotor_effectiveness,
        "ground_contact": ground_contact, "ground_impact_speed": ground_impact_speed_mps,
    }
    if measured_state is not None:
        optional.update(measured_position=measured_state[:, :, 0:3],
                        measured_velocity=measured_state[:, :, 3:6],
                        measured_attitude=measured_state[:, :, 6:9],
                        measured_attitude_rate=measured_state[:, :, 9:12])
    integer = {"packet_age": np.int64, "agent_active": np.int8, "ground_contact": np.int8}
    for name, dims, unit, long_name in _OPTIONAL:
        if optional.get(name) is not None:
            value = np.asarray(optional[name], dtype=integer.get(name, float))
            data[name] = (dims, value, {"long_name": long_name, "units": unit})
    names = np.array(list(controller_var_names), dtype=str)
    coords = {
        "time": np.asarray(time_s, dtype=float), "agent": np.arange(1, n + 1, dtype=np.int32),
        "axis": list(AXES), "angle": list(ANGLES),
        "rotor": np.arange(1, 5, dtype=np.int32), "controller_var": names,
    }
    coords = {k: (k, v, _coord_attrs(k)) for k, v in coords.items()}
    if controller_var_units is not None:
        coords["controller_var_units"] = ("controller_var",
                                          np.array(list(controller_var_units), dtype=str),
                                          {"long_name": "UDUNITS unit of each controller state"})
        data["controller_state"][2]["comment"] = "units per entry: controller_var_units"
    else:
        data["controller_state"][2]["comment"] = (
            "each entry in the controller's own units (see the controller's documentation); "
            "units '1' marks them as not converted")
    created = datetime.now(UTC).isoformat(timespec="seconds")
    version, revision = package_version(), source_revision()
    what = " / ".join(str(attrs[k]) for k in ("scenario", "controller") if attrs.get(k))
    global_attrs = {
        "Conventions": CONVENTIONS,
        "title": f"quadswarm formation flight{': ' + what if what else ''}",
        "source": f"quadswarm {version} (source revision {revision}), compiled RK4 simulation",
        "history": f"{created}: simulated by quadswarm {version} (source revision {revision})",
        "references": "L. F. C. Ccari et al., IEEE Access 12 (2024), section VI; "
                      "docs/timeseries.md",
        **FRAMES,
        "created_utc": created,
        "source_revision": revision,
        **attrs,
    }
    return xr.Dataset(data, coords=coords, attrs=global_attrs)


def _coord_attrs(name: str) -> dict[str, str]:
    unit, long_name = _COORDS[name]
    attrs = {"long_name": long_name} | ({"units": unit} if unit is not None else {})
    return attrs | ({"standard_name": "time", "axis": "T"} if name == "time" else {})


# --- atomic files and staged directories -------------------------------------------------------

INCOMPLETE = "INCOMPLETE"
"""Name of the file that marks a result directory as incomplete (an interrupted run)."""
MARKER = ".quadswarm"
"""Name of the file that marks a directory as written by :func:`staged_directory`: only such a
directory (or an empty one) is replaced with ``force``."""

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

    ``target`` must be absent or an empty directory, or ``force`` must be given and ``target``
    be a directory written here before (it holds a :data:`MARKER` file, which every directory
    written here gets): then the old directory is replaced as a whole, none of its files stays
    beside the new ones. Any other directory (a project folder, the home directory) is never
    removed. These checks and the creation of the temporary sibling happen on entry, before any
    work, so a read-only or full disk or a parent that is a file is reported at once. They are
    made again at the end: if something else filled ``target`` meanwhile, it is left as it is
    and the results go to a new sibling ``NAME-2`` (``-3``, ...), named in the error.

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
        ``target`` exists and is not a directory, is a dangling symbolic link or not valid
        UTF-8, is not empty (without ``force``, or not written here), holds the current
        directory, or was filled by something else while the block ran.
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
                mark_incomplete(stage, "interrupted before the command ended; what it wrote "
                                "before is here (a run's metrics.json says whether its "
                                "simulation ended)")
                _commit(stage, target, force)
            raise
        except StorageError as exc:  # name the file as the user knows it, not the temporary
            raise StorageError(exc.errno, str(exc).replace(str(stage), str(target)),
                               str(exc.filename).replace(str(stage), str(target))) from None
        _commit(stage, target, force)
    finally:
        _remove(stage)


def _check_target(target: Path, force: bool) -> Path:
    try:
        str(target).encode("utf-8")
    except UnicodeError:
        raise InputError(f"output path {str(target)!r} is not valid UTF-8 (the NetCDF library "
                         "cannot write it); choose another name") from None
    if target.is_symlink() and target.is_dir():
        target = target.resolve()
    elif target.is_symlink() and not target.exists():
        raise InputError(f"output path {target} is a symbolic link to {os.readlink(target)}, "
                         "which does not exist; create it or choose another output directory")
    if target.exists() and not target.is_dir():
        raise InputError(f"output path {target} exists and is not a directory")
    try:
        occupied = target.is_dir() and any(target.iterdir())
    except OSError as exc:
        raise storage_error(exc, target, "read") from None
    if occupied and not force:
        raise InputError(f"output directory {target} already exists and is not empty (use "
                         "--force, or force=True in Python, to replace it as a whole)")
    if target.is_dir() and _holds_cwd(target):  # empty too: see _holds_cwd
        raise InputError(f"output directory {target} holds the current directory: it cannot "
                         "be replaced; choose another output directory")
    if occupied and not (target / MARKER).is_file():
        raise InputError(f"output directory {target} was not written by quadswarm (it has no "
                         f"{MARKER} file): --force replaces only quadswarm's own results; "
                         "choose another output directory or empty it yourself")
    return target


def _holds_cwd(target: Path) -> bool:
    """True when the directory ``target`` is or holds the current directory: replaced, even
    empty, it would leave the user's shell in a deleted folder that shows no results."""
    try:
        return Path.cwd().resolve().is_relative_to(target.resolve())
    except OSError:  # the current directory was deleted: it is not inside target
        return False


def _make_parents(target: Path) -> None:
    """Create the parents of ``target``; an existing one that is a file is an ``ENOTDIR``."""
    for parent in target.parents:
        if parent.exists() or parent.is_symlink():
            if not parent.is_dir():
                raise OSError(errno.ENOTDIR, f"{parent} is a file", str(target))
            break
    target.parent.mkdir(parents=True, exist_ok=True)


def _commit(stage: Path, target: Path, force: bool) -> None:
    """Move ``stage`` onto ``target``; an old ``target`` is moved aside first, then removed.

    ``target`` is checked again (:func:`_check_target`): if it no longer may be replaced, the
    results go to a new sibling instead and the error names it."""
    try:
        write_text(f"written by quadswarm {package_version()}\n", stage / MARKER)
        _check_target(target, force)
    except InputError as exc:
        kept = _new_sibling(stage, target)
        raise InputError(f"{exc}; it was filled while this command ran, so it was left as it "
                         f"is: the results are in {kept}") from None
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


def _new_sibling(stage: Path, target: Path) -> Path:
    """Move ``stage`` to the first free ``NAME-2``, ``NAME-3``, ... beside ``target``."""
    k = 2
    while True:
        kept = target.with_name(f"{target.name}-{k}")
        try:
            kept.mkdir()  # claimed atomically; the move replaces the empty directory
            with deferred_signals():
                os.chmod(stage, 0o777 & ~_umask())
                os.replace(stage, kept)
                _LIVE.discard(stage)
            return kept
        except FileExistsError:
            k += 1
        except OSError as exc:
            raise storage_error(exc, kept, "move into place") from None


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
    """Write ``ds`` to NetCDF-4 atomically, every data variable compressed (:data:`COMPRESSION`)."""
    encoding = {name: dict(COMPRESSION) for name in ds.data_vars}
    encoding |= {name: {"_FillValue": None} for name in ds.coords  # CF: coordinates have no
                 if ds[name].dtype.kind == "f"}                   # missing values
    with atomic_path(target) as tmp:
        try:
            ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
        except RuntimeError as exc:  # the netCDF library says "HDF error" for a full disk
            free = shutil.disk_usage(tmp.parent).free
            code = (errno.ENOSPC if free < ds.nbytes + 2**20 else errno.EFBIG
                    if _file_size_limit() < ds.nbytes + 2**20 else errno.EIO)
            raise storage_error(OSError(code, str(exc)), target) from None
    return Path(target)


def _file_size_limit() -> float:
    """The largest file this process may write [bytes] (``ulimit -f``; inf without one)."""
    try:
        import resource
    except ImportError:  # not POSIX
        return math.inf
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    return math.inf if limit == resource.RLIM_INFINITY else limit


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
