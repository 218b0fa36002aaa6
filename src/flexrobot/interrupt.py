"""SIGINT and SIGTERM as a clean stop: the run ends at its next step and keeps what it computed.

:func:`handling_signals` (used by ``flexrobot``'s ``main``) installs a handler that records the signal;
:func:`poll`, called once per step by the run loops (through :meth:`flexrobot.envelope.Envelope.check`),
raises :class:`~flexrobot.errors.Interrupted`, which the loops catch like a divergence to return their
partial results. Outside a polling loop (setting up, or a phase that does not poll for a while) the handler
raises at once; while results are written (:func:`deferred`) it only records, so files are never cut.
The Python API is unaffected unless it asks: without the handler, Ctrl-C is a KeyboardInterrupt as usual.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time

from .errors import Interrupted

#: Seconds since the last :func:`poll` after which a signal interrupts at once (no loop is polling).
POLL_TIMEOUT_S = 0.5

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    installed = False
    pending = None      # number of the first signal received, or None
    last_poll = 0.0     # time.monotonic() of the last poll
    deferring = 0       # depth of deferred() blocks


def _handler(signum, frame):
    if _State.pending is None:
        _State.pending = signum
    if not _State.deferring and time.monotonic() - _State.last_poll > POLL_TIMEOUT_S:
        raise Interrupted(_State.pending)


def poll() -> None:
    """Raise :class:`~flexrobot.errors.Interrupted` if a signal was received (call once per step).

    Examples
    --------
    >>> import os
    >>> with handling_signals():
    ...     poll()                      # nothing received: returns
    ...     with deferred():
    ...         os.kill(os.getpid(), signal.SIGINT)
    ...     poll()
    Traceback (most recent call last):
    ...
    flexrobot.errors.Interrupted: interrupted by SIGINT
    """
    if _State.installed:
        _State.last_poll = time.monotonic()
        if _State.pending is not None and not _State.deferring:
            raise Interrupted(_State.pending)


def pending():
    """The number of the signal received since :func:`handling_signals` began, or None.

    Examples
    --------
    >>> import os
    >>> with handling_signals():
    ...     with deferred():
    ...         os.kill(os.getpid(), signal.SIGTERM)
    ...     print(pending() == signal.SIGTERM)
    True
    >>> print(pending())
    None
    """
    return _State.pending


@contextlib.contextmanager
def handling_signals():
    """Within the block, SIGINT and SIGTERM stop the run at its next step (see the module docstring).

    Examples
    --------
    >>> before = signal.getsignal(signal.SIGINT)
    >>> with handling_signals():
    ...     signal.getsignal(signal.SIGINT) is before
    False
    >>> signal.getsignal(signal.SIGINT) is before   # restored after the block
    True
    """
    if threading.current_thread() is not threading.main_thread():  # only the main thread gets signals
        yield
        return
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    _State.installed, _State.pending, _State.last_poll, _State.deferring = True, None, 0.0, 0
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _State.installed, _State.pending, _State.last_poll = False, None, 0.0


@contextlib.contextmanager
def deferred():
    """Within the block a signal is only recorded (results being written are written whole).

    Examples
    --------
    >>> import os
    >>> with handling_signals():
    ...     with deferred():
    ...         os.kill(os.getpid(), signal.SIGINT)   # recorded, not raised
    ...         print("file written whole")
    ...     pending() == signal.SIGINT
    file written whole
    True
    """
    _State.deferring += 1
    try:
        yield
    finally:
        _State.deferring -= 1
