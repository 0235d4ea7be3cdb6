"""Formation controllers, chosen by name: the built-in ones, or your own from your own file.

Anywhere a controller name is accepted (a scenario's ``controller``, ``--controller``, the
API), ``path/to/file.py:NAME`` names the :class:`~.base.Controller` value ``NAME`` defined in
that file (``path/to/file.py`` alone works when the file defines exactly one). It is compiled
into the simulation loop exactly like a built-in controller, under a tag that carries the hash
of the file: a second process loads it from the disk cache, an edit of the file compiles it
again. The contract is :mod:`quadswarm.controllers.base`, walked through in
``docs/extending.md``.

Dispatch: the loop is compiled once per controller *tag* (the registry assigns it: the
module and name of the step function for a built-in, the file and its hash for a user's
controller); :func:`controller_step` resolves the tag at compile time, so there is no
if-ladder of ids, and a run compiles only the controller it flies.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import sys
import uuid
from dataclasses import replace
from pathlib import Path

from numba import types
from numba.extending import overload

from .._jit import jit, jit_counting, python
from . import abrinftsmc, drfc, openloop, pcfsmc, pid
from .base import (
    LANE_STEP_PARAMETERS,
    STEP_PARAMETERS,
    Command,
    Controller,
    ControllerError,
    ControllerOptions,
    Network,
)

__all__ = [
    "BUILTIN_TAGS",
    "LANE_STEP_PARAMETERS",
    "REGISTRY",
    "STEP_PARAMETERS",
    "Command",
    "Controller",
    "ControllerError",
    "ControllerOptions",
    "Network",
    "controller_step",
    "get_controller",
    "jit",
    "register",
]

REGISTRY: dict[str, Controller] = {}
"""Registered controllers by name (built-ins, and user controllers once loaded by file)."""
_BY_TAG: dict[str, Controller] = {}


def _builtin_tag(spec: Controller) -> str:
    fn = python(spec.step)
    return f"builtin:{fn.__module__}.{fn.__qualname__}"


def _in_package(spec: Controller) -> bool:
    """Whether the step of ``spec`` is one of the package's own."""
    return python(spec.step).__module__.startswith(f"{__name__}.")


def _source_digest(fn) -> str:
    """A hash of the source of a step from outside the package: of its whole file (the
    loop's disk cache sees edits of the package's own files only), else of its own text,
    else (no source at all) one unique to this process, never found in the cache."""
    try:
        source = Path(inspect.getsourcefile(fn) or "").read_bytes()
    except (TypeError, OSError):
        try:
            source = inspect.getsource(fn).encode()
        except (TypeError, OSError):
            return uuid.uuid4().hex[:16]
    return hashlib.sha256(source).hexdigest()[:16]


def register(spec: Controller, tag: str | None = None) -> Controller:
    """Check ``spec`` against the contract, give it its tag and add it to :data:`REGISTRY`.

    Returns the registered spec (with ``tag`` set: for a step from outside the package, its
    module and name and the hash of its source file, so that an edit of that file compiles
    the loop again). The name of a built-in controller cannot be taken by another one; one
    of yours (from a file, or registered again after an edit) replaces an earlier one of the
    same name (the name is what its options go under).
    """
    spec.check()
    fn = python(spec.step)
    if not _in_package(spec):  # a step of yours may allocate
        options = {k: v for k, v in getattr(spec.step, "targetoptions", {}).items()
                   if k != "nopython" and v is not None}  # yours, if you compiled it
        spec = replace(spec, step=jit_counting(fn, **options))
        tag = tag or f"{_builtin_tag(spec)}:{_source_digest(fn)}"  # an edit: compiled again
    tag = tag or _builtin_tag(spec)
    known = REGISTRY.get(spec.name)
    if known is not None and known.tag != tag and _in_package(known):
        raise ControllerError(f"controller name {spec.name!r} is taken by a built-in "
                              "controller; give yours another name")
    spec = replace(spec, tag=tag)
    REGISTRY[spec.name] = spec
    _BY_TAG.setdefault(tag, spec)
    return spec


_PACKAGE_SPECS = (abrinftsmc.CONTROLLER, abrinftsmc.LITERAL, openloop.CONTROLLER,
                  pcfsmc.CONTROLLER, drfc.CONTROLLER, pid.CONTROLLER)
for _spec in _PACKAGE_SPECS:
    register(_spec)
BUILTIN_TAGS: dict[str, str] = {name: spec.tag for name, spec in REGISTRY.items()}
"""The package's own controllers (every process has them) by name, with their tags."""


def is_file_reference(name: str) -> bool:
    """Whether a controller name refers to a file (``path.py`` or ``path.py:NAME``)."""
    return name.endswith(".py") or ".py:" in name  # a folder of the path may hold a ':'


def split_file_reference(reference: str) -> tuple[str, str]:
    """``(path, NAME)`` of ``path.py:NAME``, or ``(path, "")`` of ``path.py``: the path ends
    at the last ``.py`` that ends the reference or comes before its ``:NAME`` (a folder of
    the path may hold ``.py`` or ``:`` itself)."""
    if reference.endswith(".py"):
        return reference, ""
    path_text, _, attr = reference.rpartition(".py:")
    return path_text + ".py", attr


def get_controller(name: str) -> Controller:
    """The controller ``name``: registered, or loaded from ``path.py[:NAME]``.

    Raises :class:`ControllerError` (a ValueError) with one line: the known names for an
    unknown one, the file and what is wrong for a bad file.
    """
    if not isinstance(name, str) or not name.strip():
        raise ControllerError(f"a controller name must be a non-empty string, got {name!r}")
    if name in REGISTRY:
        return REGISTRY[name]
    if is_file_reference(name):
        return load_controller_file(name)
    known = ", ".join(sorted(REGISTRY))
    raise ControllerError(f"unknown controller {name!r} (known: {known}; or path/to/file.py:NAME "
                          "for your own)")


def load_controller_file(reference: str) -> Controller:
    """Load and register the controller of ``path.py[:NAME]`` (see the module docstring)."""
    path_text, attr = split_file_reference(reference)
    path = Path(path_text).expanduser().resolve()
    where = f"{path}"
    try:
        source = path.read_bytes()
    except OSError as exc:
        raise ControllerError(f"{where}: cannot read the controller file "
                              f"({exc.strerror or exc})") from None
    digest = hashlib.sha256(source).hexdigest()[:16]
    module = _import_file(path, source, digest)
    if attr:
        spec = getattr(module, attr, None)
        if spec is None:
            raise ControllerError(f"{where}: defines no {attr!r}")
    else:
        found = _own_controllers(module)
        if len(found) != 1:
            raise ControllerError(f"{where}: defines {len(found)} Controller values; name one "
                                  "as path.py:NAME")
        spec = found[0]
        attr = next(k for k, v in vars(module).items() if v is spec)
    if not isinstance(spec, Controller):
        raise ControllerError(f"{where}: {attr} is not a quadswarm.controllers.Controller (an "
                              f"{type(spec).__name__})")
    try:
        return register(replace(spec, source=f"{path}:{attr}"),
                        tag=f"file:{path}:{attr}:{digest}")
    except ControllerError as exc:
        raise ControllerError(f"{where}: {exc}") from None


def _own_controllers(module) -> list[Controller]:
    """The distinct :class:`Controller` values of ``module``: one under two names counts
    once, and the package's own, imported there, not at all."""
    package = {id(spec) for spec in (*_PACKAGE_SPECS, *REGISTRY.values())}
    return list({id(v): v for v in vars(module).values()
                 if isinstance(v, Controller) and id(v) not in package}.values())


def _import_file(path: Path, source: bytes, digest: str):
    """The module of the file at ``path`` made from ``source``, the very bytes whose hash
    ``digest`` tags its compiled loop (the file may be saved again while it is imported)."""
    name = f"quadswarm_user_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ControllerError(f"{path}: not an importable Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        exec(compile(source, str(path), "exec", dont_inherit=True), module.__dict__)  # noqa: S102
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - any error in the user's file
        del sys.modules[name]  # is reported in one line; sys.exit() there would end the run
        raise ControllerError(f"{path}: cannot load it: {type(exc).__name__}: {exc}") from None
    return module


def spec_for_tag(tag: str) -> Controller:
    """The controller compiled under ``tag``."""
    return _BY_TAG[tag]


def controller_step(tag, t, period, sensed, leader, network, nominal, p, cs, work, cmd, lanes):
    """Call the step of the controller registered under ``tag`` with the arguments of
    :data:`LANE_STEP_PARAMETERS`; ``lanes`` is left out for a step that declares none
    (:data:`STEP_PARAMETERS`). In compiled code ``tag`` is a literal string and the call is
    resolved when the loop is compiled."""
    spec = _BY_TAG[tag]
    args = (t, period, sensed, leader, network, nominal, p, cs, work, cmd)
    if spec.takes_lanes:
        spec.step(*args, lanes)
    else:
        spec.step(*args)


@overload(controller_step)
def _controller_step_compiled(tag, t, period, sensed, leader, network, nominal, p, cs, work,
                              cmd, lanes):
    if not isinstance(tag, types.StringLiteral):
        return None  # numba retries with the literal tag
    spec = _BY_TAG.get(tag.literal_value)
    if spec is None:
        raise ControllerError(f"no controller is registered under {tag.literal_value!r}")
    step = spec.step
    types_ = (t, period, sensed, leader, network, nominal, p, cs, work, cmd)
    if spec.source:  # what a step returned would never be released in the loop
        signature = (*types_, lanes) if spec.takes_lanes else types_
        step.compile(signature)
        returned = step.overloads[signature].signature.return_type
        if returned != types.none:
            raise ControllerError(f"its step returns {returned}: a step returns nothing (it "
                                  "writes its commands into cmd)")

    if spec.takes_lanes:
        def impl(tag, t, period, sensed, leader, network, nominal, p, cs, work, cmd, lanes):
            step(t, period, sensed, leader, network, nominal, p, cs, work, cmd, lanes)
    else:
        def impl(tag, t, period, sensed, leader, network, nominal, p, cs, work, cmd, lanes):
            step(t, period, sensed, leader, network, nominal, p, cs, work, cmd)
    return impl
