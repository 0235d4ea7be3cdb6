"""One place that decides how the numerical core is compiled, and keeps its disk cache honest.

Every hot function is a plain Python function on arrays decorated with :func:`jit`. With
``NUMBA_DISABLE_JIT=1`` in the environment the very same functions run as pure Python (the
debugging path); otherwise numba compiles them once and caches the machine code on disk, so a
second process does not compile again.

The cache directory
    numba's cache of a function is invalidated only when *its own* source file changes, not
    when a function it calls (in another module) does. The cache therefore lives in a directory
    keyed by a hash of every compiled module of the package: any change to the numerical core
    gets a fresh cache, and so do ``QUADSWARM_LIBM=1`` (:mod:`quadswarm.elementary` then calls
    libm) and ``QUADSWARM_FMA=0`` (no fused multiply-add): same sources, other machine code.
    The directory is ``$QUADSWARM_CACHE_DIR`` or ``$XDG_CACHE_HOME/quadswarm`` (default
    ``~/.cache/quadswarm``), with one ``numba-<hash>`` folder per version of the core. A
    controller from a user's file is compiled under a tag that carries the hash of that file
    (:mod:`quadswarm.controllers`), so an edit recompiles.

Trust
    * If that directory cannot be used (not creatable, not writable, a file), the process says
      so in one line and compiles into a private temporary cache of its own; numba is never
      allowed to fall back to a cache inside the source tree (which would not see edits of
      other modules and could give stale results).
    * Every cache data file gets its SHA-256 written beside it when numba saves it, and is
      loaded only if the checksum matches; an index that does not unpickle is treated as
      empty. A damaged entry (truncated, overwritten) is discarded with a one-line notice and
      compiled again; a process never crashes on a broken cache, and concurrent processes
      sharing the cache never invalidate each other's entries: data files are named after
      their keys and written before the index names them, and an index is read, changed and
      written under a file lock (:func:`_index_locked`; :mod:`quadswarm.warmup` compiles
      several loops in processes side by side).
    * A cache that cannot be written (full or read-only disk) is reported once; the compiled
      code is then kept in memory for the rest of the process (:func:`call_compiled`).

Vectorizing
    LLVM vectorizes a loop over lanes only if it can check at run time that the arrays it
    writes do not overlap the ones it reads; its default budget for such checks (8 pointer
    pairs) is too small for a loop that reads and writes many rows of state
    (:func:`quadswarm.lanes.plant_lanes`: "too many memory checks needed").
    :data:`VECTORIZER_OPTIONS` raise it for the process when the package is imported. They
    change only whether LLVM may vectorize (behind the checks, with the scalar loop where they
    fail), not what any loop computes; they are part of the cache key. (LLVM gives such a loop
    a main vector body of 32 lanes and leaves the rest to scalar code; vectorizing that rest
    too, ``-epilogue-vectorization-force-VF=8``, made the lane layout's packs faster but the
    default row layout's slower, so it is not set: ``docs/performance.md``.)

Fused multiply-add
    Every function is compiled with LLVM's ``contract`` flag (numba's ``fastmath={"contract"}``,
    and only that one of the fast-math flags): a product followed by a sum may become one FMA
    instruction, rounded once instead of twice. No other rewriting is allowed (no
    reassociation, no assumption about NaN, inf or signed zeros), so no result gets less
    accurate; but results change in the last bits against code without it, such as the
    pure-Python path (``NUMBA_DISABLE_JIT=1``), which cannot fuse. The RK4 stages, the plant,
    the controllers and the polynomials of :mod:`quadswarm.elementary` are chains of such
    products and sums: fusing them made batches 2-27 % faster in three invocations and left
    single runs level (``docs/performance.md``). ``QUADSWARM_FMA=0`` compiles without it (and
    then the compiled elementary functions give the pure-Python path's bits); it is part of
    the cache key.

Reference counting
    numba counts the references to every array it passes on or views (an atomic increment and
    decrement of the array's count, in a locked instruction); in the simulation loop, which
    allocates nothing and holds every array for the whole call, that counting was about a
    seventh of its time. :func:`jit_borrowing` compiles a function without it, and the
    functions it calls are compiled the same way unless they say otherwise: the loop
    (``simulator.run_range``) and everything it calls borrow their arrays from Python, which
    also makes the loop's scratch (``simulator.loop_work``). Such code cannot allocate (numba
    refuses to compile an allocation there) and must not return an array
    (``tests/test_batch_and_jit.py`` checks the loop's LLVM IR for counts and that the runs
    allocate nothing through numba's runtime). The functions of the loop are decorated with
    it themselves, so that they are compiled without counting whoever compiles them first
    (numba keeps one machine code per signature, and its cache key does not hold the flag).
    A controller's step from a user's file is compiled with :func:`jit_counting`, so that it
    may allocate.

Bounds checks
    Compiled code does not check its indices: a step that reads ``cs[i + 1]`` of the last
    agent reads whatever memory lies there, and the run goes on, silently wrong.
    ``QUADSWARM_BOUNDSCHECK=1`` compiles everything with numba's bounds checks (slower; its
    own cache, so that the checked code is really what runs, which ``NUMBA_BOUNDSCHECK=1``
    alone would not get from a filled cache): an index out of bounds then stops the run with
    an ``IndexError``, which the loop reports naming the controller's file
    (``simulator._drive``).

Notices go to the ``quadswarm`` logger (the CLI prints them on stderr).
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import logging
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import llvmlite.binding
import numba
from numba.core import caching, event, types

_PACKAGE = Path(__file__).resolve().parent
log = logging.getLogger("quadswarm")

__all__ = [
    "cache_dir",
    "call_compiled",
    "compile_notices",
    "jit",
    "jit_borrowing",
    "jit_counting",
    "jit_inline",
    "python",
]


def _switch(name: str, default: bool, what: str) -> bool:
    """The 0/1 environment switch ``name`` (read once, at import); ``what`` says what its
    default does, for the notice about a value that is neither."""
    value = os.environ.get(name, "").strip()
    if value not in ("", "0", "1"):
        log.warning("quadswarm: %s=%r is neither 0 nor 1; %s", name, value, what)
        return default
    return default if value == "" else value == "1"


LIBM = _switch("QUADSWARM_LIBM", False, "the package's own elementary functions are used")
"""``QUADSWARM_LIBM=1``: :mod:`quadswarm.elementary` calls libm; part of the cache key."""

FMA = _switch("QUADSWARM_FMA", True, "multiplies and adds are fused where LLVM finds them")
"""``QUADSWARM_FMA=0`` forbids fused multiply-adds (see *Fused multiply-add* above); part of
the cache key."""

BOUNDSCHECK = _switch("QUADSWARM_BOUNDSCHECK", False,
                      "indices are not checked") or bool(numba.config.BOUNDSCHECK)
"""``QUADSWARM_BOUNDSCHECK=1`` (or numba's own ``NUMBA_BOUNDSCHECK=1``) checks every index of
compiled code (see *Bounds checks* above); part of the cache key."""

FASTMATH = {"contract"} if FMA else False
"""numba's ``fastmath`` option for every compiled function of the core (tests that compile
loops over its functions use it too, to test the code the simulation runs)."""

VECTORIZER_OPTIONS = ("-runtime-memory-check-threshold=1024",
                      "-vectorize-memory-check-threshold=1024")
"""LLVM options set at import (see *Vectorizing* above)."""
for _option in VECTORIZER_OPTIONS:
    llvmlite.binding.set_option("quadswarm", _option)


def _core_hash() -> str:
    digest = hashlib.sha256(numba.__version__.encode() + (b" libm" if LIBM else b"")
                            + (b"" if FMA else b" no-fma")
                            + (b" boundscheck" if BOUNDSCHECK else b"")
                            + " ".join(VECTORIZER_OPTIONS).encode())
    for path in sorted(_PACKAGE.rglob("*.py")):
        text = path.read_bytes()
        if b"@jit" in text or b"@overload" in text:  # what compiles, and how calls resolve
            digest.update(path.relative_to(_PACKAGE).as_posix().encode() + text)
    return digest.hexdigest()[:16]


def configured_cache_dir() -> Path:
    """The cache directory the environment asks for (it may turn out unusable)."""
    base = os.environ.get("QUADSWARM_CACHE_DIR") or Path(
        os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "quadswarm"
    return Path(base) / f"numba-{_core_hash()}"


def _usable(path: Path) -> str | None:
    """None if ``path`` can hold the cache, else the reason in a few words."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return None


def _choose_cache_dir() -> Path:
    wanted = configured_cache_dir()
    reason = _usable(wanted)
    if reason is None:
        return wanted
    private = Path(tempfile.mkdtemp(prefix="quadswarm-numba-"))
    atexit.register(shutil.rmtree, private, ignore_errors=True)
    log.warning("quadswarm: the compile cache %s cannot be used (%s); compiling into a private "
                "temporary cache for this process only (set QUADSWARM_CACHE_DIR to a writable "
                "folder to keep compiled code between runs)", wanted, reason)
    return private


_CACHE_DIR = _choose_cache_dir()
_KEPT = (f"once: the machine code is cached in {_CACHE_DIR}"
         if _CACHE_DIR == configured_cache_dir() else "for this process only: no usable cache")
"""Where a compiled loop is kept, for the notices."""
numba.config.CACHE_DIR = str(_CACHE_DIR)
# only the directory above, never a cache beside the sources (it would not see edits of the
# modules a function calls, see the module docstring)
caching.CacheImpl._locator_classes = [caching.UserProvidedCacheLocator]


def cache_dir() -> Path:
    """Directory of the on-disk compilation cache this process uses."""
    return _CACHE_DIR


# --- integrity of the cache entries --------------------------------------------------------

_CHECK = ".sha256"
"""Suffix of the checksum written beside every cache data file (``<file>.nbc.sha256``)."""


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


_discarded: list[str] = []  # the damaged cache entries discarded by this process


def _discard(path: Path, what: str) -> None:
    """Remove a damaged cache file and its checksum; one notice per process (a cache damaged
    as a whole gave a line for each of its entries)."""
    if not _discarded:
        log.warning("quadswarm: discarded a damaged compile-cache %s (%s); the code is compiled "
                    "again (any further damaged entries are discarded without a notice)", what,
                    path.name)
    _discarded.append(path.name)
    for damaged in (path, path.with_name(path.name + _CHECK)):
        with contextlib.suppress(OSError):
            damaged.unlink()


_save_data = caching.IndexDataCacheFile._save_data
_load_data = caching.IndexDataCacheFile._load_data
_load_index = caching.IndexDataCacheFile._load_index


def _save_data_checked(self, name, data):
    """numba's data file, then its checksum beside it (both written atomically)."""
    _save_data(self, name, data)
    path = Path(self._data_path(name))
    check = path.with_name(path.name + _CHECK)
    with self._open_for_write(str(check)) as f:
        f.write(_digest(path.read_bytes()).encode())


def _load_data_checked(self, name):
    """numba's data file if its checksum matches; a damaged or unchecked one is discarded
    (numba then compiles again: it treats an unreadable entry as missing)."""
    path = Path(self._data_path(name))
    try:
        expected = path.with_name(path.name + _CHECK).read_text().strip()
        good = _digest(path.read_bytes()) == expected
    except FileNotFoundError:
        good = False
    if not good:
        if path.exists():
            _discard(path, "entry")
        raise OSError(f"cache entry {name} is missing or damaged")
    return _load_data(self, name)


def _load_index_checked(self):
    """numba's index of a cached function; an unreadable one is discarded (empty index)."""
    try:
        return _load_index(self)
    except Exception:  # noqa: BLE001 - a truncated or garbled pickle raises anything
        _discard(Path(self._index_path), "index")
        return {}


def _save_keyed(self, key, data):
    """numba's ``save``, with the data file named after the entry's key.

    numba numbers a function's data files in the order entries are added: two processes that
    add different entries at once (e.g. the loop's recorder specialized for two controllers)
    both pick number 1, and when one writes the index and the other the data last, the index
    names one specialization's key and the other's machine code, which then runs, silently
    wrong. Named after the key, two entries never share a file; an index entry that the other
    process overwrote is only compiled again, and that happens only where the index cannot be
    locked (:func:`_index_locked`).
    """
    name = self._data_name_pattern.replace("{number:d}", _digest(str(key).encode())[:16])
    self._save_data(name, data)  # first: an index entry never names data not yet written
    with _index_locked(self._index_path):
        overloads = self._load_index()
        if overloads.get(key) != name:
            overloads[key] = name
            self._save_index(overloads)


@contextlib.contextmanager
def _index_locked(index_path: str) -> Iterator[None]:
    """Hold an exclusive lock (``<index>.lock``, POSIX ``flock``) while an index is read,
    changed and written, so that processes adding entries to one function's index at once
    (:mod:`quadswarm.warmup`'s workers) keep each other's entries. Without ``fcntl``
    (Windows), where the lock file cannot be opened (a read-only cache) or locked (a network
    file system without locks), no lock: an entry may then be lost to a race and compiled
    again, never swapped."""
    try:
        import fcntl
        lock = open(index_path + ".lock", "a")  # noqa: SIM115 - closed below
    except (ImportError, OSError):
        yield
        return
    with lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX)
        except OSError:
            yield
            return
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


caching.IndexDataCacheFile.save = _save_keyed
caching.IndexDataCacheFile._save_data = _save_data_checked
caching.IndexDataCacheFile._load_data = _load_data_checked
caching.IndexDataCacheFile._load_index = _load_index_checked


# --- decorators -----------------------------------------------------------------------------

_OPTIONS = {"cache": True, "error_model": "numpy", "nogil": True, "fastmath": FASTMATH,
            **({"boundscheck": True} if BOUNDSCHECK else {})}
_DISPATCHERS: list[Any] = []
"""Every dispatcher made by the decorators below (their caches can be switched off)."""


def jit(fn):
    """Compile ``fn`` with numba in nopython mode, cached on disk.

    ``error_model="numpy"`` makes a division by zero give inf/NaN instead of raising, so a
    diverging simulation is detected by the loop's own checks and reported with its time.
    """
    return _made(numba.njit(**_OPTIONS)(fn))


def jit_inline(fn):
    """Like :func:`jit`, inlined into its callers by numba (small hot helpers)."""
    return _made(numba.njit(**_OPTIONS, inline="always")(fn))


def jit_borrowing(fn):
    """Like :func:`jit`, compiled without numba's reference counting (NRT): every array it
    reads is borrowed from a caller that outlives the call.

    For the simulation loop, which allocates nothing: reference counting there is only the
    atomic increments and decrements of the arrays' counts, one pair for each array a call or
    a view takes, which cost about a seventh of the loop's time (``docs/performance.md``).
    The functions it calls that do not say otherwise are compiled the same way. Such a
    function must not allocate (numba refuses to compile it then) and must not return an
    array, which its caller would count once too often or never release.
    """
    return _made(numba.njit(**_OPTIONS, _nrt=False)(fn))


def jit_counting(fn, **options: Any):
    """Like :func:`jit` (``options`` added to or replacing its own), with numba's reference
    counting whoever calls it: for code that may allocate, such as a controller's step from a
    user's file, which the loop (:func:`jit_borrowing`) would otherwise compile without it."""
    return _made(numba.njit(**{**_OPTIONS, **options, "_nrt": True})(fn))


def python(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The Python function of the compiled ``fn`` (``fn`` itself where nothing compiles): for
    Python code that calls what compiled code calls, without compiling it for Python's types
    (the scratch the loop is handed, ``simulator.loop_work``)."""
    return getattr(fn, "py_func", fn)


def _made(dispatcher):
    if hasattr(dispatcher, "py_func"):
        _DISPATCHERS.append(dispatcher)
    return dispatcher


# --- compiling entry points: notices and a cache that refuses to be written -------------------


class _Notice(event.Listener):
    """Logs one line when one of the watched dispatchers really compiles (not on a cache
    load), for the signatures ``describe`` names."""

    def __init__(self, watched: dict[Any, Callable[[tuple], str | None]]) -> None:
        self.watched = watched

    def on_start(self, ev: event.Event) -> None:
        data = ev.data or {}
        describe = self.watched.get(data.get("dispatcher"))
        if describe is None:
            return
        what = describe(tuple(data.get("args", ())))
        if what:
            log.info("quadswarm: compiling %s (%s)", what, _KEPT)

    def on_end(self, ev: event.Event) -> None:
        pass


@contextlib.contextmanager
def compile_notices(watched: dict[Any, Callable[[tuple], str | None]]) -> Iterator[_Notice]:
    """Within the block, announce real compilations of the watched dispatchers.

    ``watched`` maps a dispatcher to a function of the numba argument types that returns a
    description (or None: not worth a notice, e.g. a typing pass that asks for literals).
    """
    notice = _Notice(watched)
    if numba.config.DISABLE_JIT:
        yield notice
        return
    with event.install_listener("numba:compile", notice):
        yield notice


def specialization(dispatcher, *args) -> Callable[..., Any]:
    """The compiled function of ``dispatcher`` for these arguments, whose first one is a
    literal string (the controller tag), to call without numba's dispatch; compiled, or
    loaded from the cache, for that signature if it is not yet.

    A dispatcher called from Python with a ``str`` types it as a plain string, which the
    function then asks to see as a literal: numba runs its first compiler passes (numba's
    inlining among them) once more with the plain string on every such call, which for the
    simulation loop, one function with everything inlined, took one to two seconds. Compiling
    for the literal signature and calling the specialization directly avoids that. Without
    compilation (``NUMBA_DISABLE_JIT=1``) it is the function itself.
    """
    if numba.config.DISABLE_JIT:
        return dispatcher
    sig = literal_signature(dispatcher, *args)
    if sig not in dispatcher.overloads:
        dispatcher.compile(sig)
    return dispatcher.overloads[sig].entry_point


def literal_signature(dispatcher, *args) -> tuple:
    """numba's argument types of ``dispatcher`` for these arguments, the first one (the
    controller tag) as a literal string: the key of its compiled overloads and of its cache
    entries (what a call from Python compiles, once the function asked for the literal)."""
    return (types.literal(args[0]), *(dispatcher.typeof_pyval(a) for a in args[1:]))


def literal_tag(args: tuple) -> str | None:
    """The literal string of a first argument (the controller tag), None if not literal."""
    return args[0].literal_value if args and isinstance(args[0], types.StringLiteral) else None


def call_compiled(call: Callable[[], Any], extra: tuple = ()) -> Any:
    """``call()``, which may compile; if saving machine code to the cache fails (full or
    read-only disk), say so once and keep compiled code in memory for the rest of the
    process (the caches of this package's dispatchers and of ``extra`` are switched off)."""
    for attempt in range(3):
        try:
            return call()
        except OSError as exc:
            if numba.config.DISABLE_JIT or attempt == 2:
                raise
            if attempt == 0:
                log.warning("quadswarm: cannot write the compile cache in %s (%s); compiled "
                            "code is kept in memory for this process only", _CACHE_DIR,
                            exc.strerror or exc)
            for dispatcher in (*_DISPATCHERS, *extra):
                dispatcher._cache = caching.NullCache()
    raise AssertionError("unreachable")
