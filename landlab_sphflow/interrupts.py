"""Signals and wall-clock limits around the engine's compiled calls.

Python runs a signal handler between two bytecodes of the main thread. One that raises
(Ctrl-C's ``KeyboardInterrupt``, or a timer's handler) right after a compiled call returns
drops what the call returned while the state it changed in place stays changed (the clock,
step count and outflow of a chunk lost, the ledger off), and one that lands inside numba's
compiler (the first run of a process) or llvmlite's finalizers leaves them half done.
:func:`deferred_signals` holds such signals while the engine runs and delivers them once
the driver has booked the chunk; :func:`wall_clock_limit` sets a deadline the driver checks
between chunks.
"""
import signal
import threading
import time
from contextlib import contextmanager

_local = threading.local()
_SIGNALS = tuple(getattr(signal, name) for name in (
    "SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT", "SIGALRM", "SIGVTALRM", "SIGPROF", "SIGUSR1",
    "SIGUSR2", "SIGCHLD", "SIGWINCH", "SIGPIPE", "SIGBREAK") if hasattr(signal, name))
"""The signals that come from outside the program (a Python handler of the faults, SIGSEGV
and the like, is left alone); reading all of them each chunk would cost ~0.1 ms."""


@contextmanager
def deferred_signals():
    """Hold the signals (of :data:`_SIGNALS`) that have a Python handler until the block
    ends, then run them.

    A signal that arrives in the block is recorded, not handled; on leaving the block the
    original handlers are put back and called in the order the signals came, so a
    ``KeyboardInterrupt`` is raised from the end of the block. Outside the main thread
    (where Python never runs handlers) this does nothing.

    Examples
    --------
    >>> import os, signal
    >>> def handler(signum, frame):
    ...     raise KeyboardInterrupt
    >>> previous = signal.signal(signal.SIGUSR1, handler)
    >>> steps = []
    >>> try:
    ...     with deferred_signals():
    ...         os.kill(os.getpid(), signal.SIGUSR1)
    ...         steps.append("booked")
    ... except KeyboardInterrupt:
    ...     steps.append("interrupted")
    >>> steps
    ['booked', 'interrupted']
    >>> _ = signal.signal(signal.SIGUSR1, previous)
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {}
    for signum in _SIGNALS:
        handler = signal.getsignal(signum)
        if callable(handler):  # SIG_DFL, SIG_IGN and C-level handlers are left alone
            saved[signum] = handler
    pending = []
    active = True

    def hold(signum, frame):
        if active:
            pending.append((signum, frame))
        else:  # still installed because a signal interrupted the restoring below
            saved[signum](signum, frame)

    for signum in saved:
        signal.signal(signum, hold)
    try:
        yield
    finally:
        active = False
        for signum, handler in saved.items():
            signal.signal(signum, handler)
        for signum, frame in pending:
            saved[signum](signum, frame)


class WallClockLimit(TimeoutError):
    """A run went past the wall-clock limit set by :func:`wall_clock_limit`."""


@contextmanager
def wall_clock_limit(seconds):
    """Runs of the engine in this thread stop with :class:`WallClockLimit` after ``seconds``.

    The driver checks the deadline between chunks of steps (see
    :data:`~landlab_sphflow.simulation.STEPS_PER_CALL`), so a run stops within one chunk
    of it. ``None`` sets no limit; nested limits keep the earlier deadline.

    Examples
    --------
    >>> with wall_clock_limit(60.0):
    ...     seconds_left() > 59.0
    True
    >>> seconds_left() is None
    True
    """
    previous = getattr(_local, "limit", None)
    limit = previous
    if seconds is not None:
        deadline = time.monotonic() + float(seconds)
        if previous is None or deadline < previous[0]:
            limit = (deadline, float(seconds))
    _local.limit = limit
    try:
        yield
    finally:
        _local.limit = previous


def seconds_left():
    """Seconds to the deadline of :func:`wall_clock_limit` in this thread; None if none."""
    limit = getattr(_local, "limit", None)
    return None if limit is None else limit[0] - time.monotonic()


def check_wall_clock(where):
    """Raise :class:`WallClockLimit` naming ``where`` if this thread's deadline has passed."""
    left = seconds_left()
    if left is not None and left <= 0.0:
        raise WallClockLimit(
            f"SPHRunout: wall-clock limit of {_local.limit[1]:g} s reached {where}"
        )
