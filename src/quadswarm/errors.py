"""What can go wrong, as exception types with one-line messages and exit statuses.

Everything a user can get wrong or the machine can refuse is raised as a
:class:`QuadswarmError` (an interrupt as :class:`Interrupted`); the command line prints its
message as one line on stderr (``quadswarm: error: ...``) and exits with its ``exit_status``;
the Python API raises the same exception with the same message. ``docs/errors.md`` lists the
cases with their messages.

======================  ======  ================================================================
type                    status  when
======================  ======  ================================================================
:class:`InputError`     2       bad input: a scenario file, a field, a value, an option, an
                                output directory in the way (also a ``ValueError``)
:class:`ResourceError`  2       the scenario needs more memory (or steps) than allowed: the
                                message gives the estimate and the option that lowers it (an
                                ``InputError``)
:class:`StorageError`   74      the file system refuses: read-only, full, a folder on the path
                                that is a file, permission (also an ``OSError``; ``EX_IOERR``)
:class:`Interrupted`    130     Ctrl-C (SIGINT); 143 for SIGTERM (128 + the signal number); a
                                ``KeyboardInterrupt``, not an ``Exception``
(diverged run)          1       not an exception: the run's result has status ``diverged`` and
                                keeps its history (:data:`DIVERGED_STATUS`)
(internal error)        70      a bug: one line naming the exception (``EX_SOFTWARE``)
======================  ======  ================================================================

:func:`install_signal_handlers` turns SIGINT and SIGTERM into :class:`Interrupted`;
:func:`deferred_signals` holds them back while a temporary file is moved or removed.
:class:`ScenarioWarning` is a valid scenario that is probably not what was meant.
:func:`whole_number` checks a count or a seed given to a function.
"""

from __future__ import annotations

import _thread
import contextlib
import errno
import numbers
import os
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any

__all__ = [
    "DIVERGED_STATUS",
    "INTERNAL_STATUS",
    "InputError",
    "Interrupted",
    "QuadswarmError",
    "ResourceError",
    "ScenarioWarning",
    "StorageError",
    "deferred_signals",
    "install_signal_handlers",
    "last_signal",
    "storage_error",
    "whole_number",
]

DIVERGED_STATUS = 1
"""Exit status of ``quadswarm run`` when the run diverged (its results are written)."""
INTERNAL_STATUS = 70
"""Exit status of an unexpected internal error (a bug; ``EX_SOFTWARE`` of sysexits.h)."""


class QuadswarmError(Exception):
    """Base of every documented error; ``str(error)`` is one readable line."""

    exit_status = 1


class InputError(QuadswarmError, ValueError):
    """Bad input: scenario file or value, command-line option, output directory in the way."""

    exit_status = 2


class ResourceError(InputError):
    """A scenario larger than the memory (or step count) allowed; the message names the
    estimate and the option that lowers it."""


class ScenarioWarning(UserWarning):
    """A valid scenario that is probably not what was meant (colliding formation offsets);
    the command line prints it as one line, ``quadswarm: warning: ...``."""


class StorageError(QuadswarmError, OSError):
    """The file system refused a read or write (read-only, full, not a directory, permission).

    Build it with :func:`storage_error`, which gives the message its path and its remedy;
    ``errno`` and ``filename`` are those of the operating system's error.
    """

    exit_status = 74

    def __str__(self) -> str:
        return self.strerror if self.strerror is not None else super().__str__()


def debug() -> bool:
    """True when ``$QUADSWARM_DEBUG`` asks for tracebacks (set, and neither empty nor 0)."""
    return os.environ.get("QUADSWARM_DEBUG", "").strip() not in ("", "0")


def whole_number(value: Any, name: str, minimum: int = 1) -> int:
    """``value`` as an ``int`` if it is a whole number (a Python or numpy integer, not a bool)
    of at least ``minimum``; otherwise an :class:`InputError` naming ``name``. A float such as
    2.5 is refused rather than truncated."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise InputError(f"{name} must be a whole number >= {minimum}, got {value!r}")
    return int(value)


class Interrupted(KeyboardInterrupt):
    """Stopped by SIGINT (Ctrl-C) or SIGTERM; ``signum`` is the signal.

    Like :class:`KeyboardInterrupt`, of which it is one, it is not an :class:`Exception`:
    ``except Exception`` does not swallow it.
    """

    def __init__(self, message: str = "interrupted", signum: int = signal.SIGINT) -> None:
        super().__init__(message)
        self.signum = int(signum)

    @property
    def exit_status(self) -> int:
        """128 + the signal number: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum


_REMEDIES = {
    errno.ENOSPC: "the disk is full: free space or write elsewhere",
    errno.EDQUOT: "the disk quota is exhausted: free space or write elsewhere",
    errno.EROFS: "the file system is read-only: write elsewhere",
    errno.EACCES: "permission denied: write elsewhere or change the permissions",
    errno.EPERM: "operation not permitted: write elsewhere or change the permissions",
    errno.ENOTDIR: "a folder on its path is a file",
    errno.EISDIR: "it is a directory",
    errno.ENAMETOOLONG: "the name is too long",
    errno.ELOOP: "too many symbolic links",
    errno.EMFILE: "too many open files",
    errno.EFBIG: "larger than this process may write (its file-size limit, ulimit -f)",
}


def storage_error(exc: OSError, path: str | os.PathLike[str] | None = None,
                  action: str = "write") -> StorageError:
    """A :class:`StorageError` for ``exc``: ``cannot write PATH: REMEDY``, one line.

    Parameters
    ----------
    exc : OSError
        The error raised by the operating system (its ``errno`` selects the remedy).
    path : path, optional
        The file or directory; default the one the error names.
    action : str
        ``"write"``, ``"read"``, ``"create"``, ...
    """
    if isinstance(exc, StorageError):
        return exc
    where = path if path is not None else (exc.filename or "?")
    reason = _REMEDIES.get(exc.errno) or (exc.strerror or str(exc) or type(exc).__name__)
    return StorageError(exc.errno, f"cannot {action} {os.fspath(where)}: {reason}",
                        os.fspath(where))


# --- interrupts -------------------------------------------------------------------------------

_received: list[int] = []  # signals handled by on_signal, newest last
_pending: list[int] = []  # those held back by deferred_signals
_depth = [0]  # nesting of deferred_signals in the main thread


def on_signal(signum: int, _frame: Any = None) -> None:
    """Signal handler for SIGINT and SIGTERM: raise :class:`Interrupted` (a KeyboardInterrupt,
    so the simulation ends with an ``interrupted`` result), or inside
    :func:`deferred_signals` raise it when the block ends."""
    _received.append(signum)
    if _depth[0]:
        _pending.append(signum)
        return
    raise Interrupted(_signal_text(signum), signum)


def _signal_text(signum: int) -> str:
    return "interrupted (Ctrl-C)" if signum == signal.SIGINT else (
        f"interrupted ({signal.Signals(signum).name})")


def install_signal_handlers() -> None:
    """Handle SIGINT and SIGTERM with :func:`on_signal` (the command line does); the record
    of received signals (:func:`last_signal`) starts afresh. An interrupt that Python drops
    is delivered again (:func:`_redeliver_dropped_interrupt`)."""
    _received.clear()
    _pending.clear()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    if sys.unraisablehook is not _redeliver_dropped_interrupt:
        _hooks[:] = [sys.unraisablehook]
        sys.unraisablehook = _redeliver_dropped_interrupt


_hooks: list[Any] = [sys.__unraisablehook__]  # the unraisable hook before ours


def _redeliver_dropped_interrupt(unraisable: Any) -> None:
    """``sys.unraisablehook`` of :func:`install_signal_handlers`: an :class:`Interrupted`
    that Python could not raise, because the signal came while a garbage-collection callback
    or a finalizer ran (Python prints such exceptions and drops them: a sweep on Dask went on
    to its end after a SIGTERM), is raised again in the main thread, and nothing is printed;
    any other unraisable exception goes to the hook there was before, except once the
    process was interrupted (the finalizer of an object whose construction the interrupt cut
    short then fails, as llvmlite's did mid-compile: noise after the one line; shown with
    ``QUADSWARM_DEBUG=1``). The signal comes again from a helper thread
    :data:`REDELIVERY_DELAY_S` later (``_thread.interrupt_main``, through :func:`on_signal`):
    raised from the hook itself it would be dropped once more."""
    exc = unraisable.exc_value
    if isinstance(exc, Interrupted):
        again = threading.Timer(REDELIVERY_DELAY_S, _thread.interrupt_main, (exc.signum,))
        again.daemon = True
        again.start()
        return
    if _received and not debug():
        return
    _hooks[0](unraisable)


REDELIVERY_DELAY_S = 0.05
"""How long after it was dropped an interrupt is delivered again [s]."""


def last_signal() -> int:
    """The last signal :func:`on_signal` handled (SIGINT if none)."""
    return _received[-1] if _received else signal.SIGINT


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back until the block ends; then the interrupt happens.

    Used around the moves and removals of temporaries, so that an interrupt cannot leave one
    half done. The signals are masked for the main thread and, with :func:`on_signal`
    installed, also held back when another thread takes them. Outside the main thread a
    no-op.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    masked = hasattr(signal, "pthread_sigmask")
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM}) if (
        masked) else None
    _depth[0] += 1
    try:
        yield
    finally:
        _depth[0] -= 1
        if masked:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        if not _depth[0] and _pending:
            signum = _pending[-1]
            _pending.clear()
            raise Interrupted(_signal_text(signum), signum)


def stderr_console() -> Any:
    """A rich console on stderr for progress bars that stops drawing when the reader of stderr
    has gone (``2>&1 | head``), and lets the command go on: rich's own ends the process
    with status 1, which threw away what the command had computed and not yet written."""
    from rich.console import Console

    class _Console(Console):
        def on_broken_pipe(self) -> None:
            self.quiet = True

    return _Console(stderr=True)
