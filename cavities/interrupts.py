"""Signals that stop a run or a sweep: SIGINT and SIGTERM become :class:`Interrupted` (a
KeyboardInterrupt), so that whatever catches Ctrl-C saves what was computed.  No FiPy here:
the sweep's parent process uses it too."""
from __future__ import annotations

import contextlib
import signal
import threading


class Interrupted(KeyboardInterrupt):
    """A run or sweep stopped by Ctrl-C, SIGINT or SIGTERM (``signal``: which), after saving."""

    def __init__(self, message="", sig=signal.SIGINT):
        super().__init__(message)
        self.signal = sig


@contextlib.contextmanager
def stop_on_signals(signals=(signal.SIGINT, signal.SIGTERM)):
    """Turn SIGINT and SIGTERM into :class:`Interrupted` while the block runs, so that a run
    stopped by ``timeout``, a batch scheduler, a container stop or ``kill -INT`` (also in a
    background process, where Python leaves SIGINT ignored) saves what it has.  The previous
    handlers come back afterwards.  Outside the main thread (where Python allows no handlers)
    the block runs unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Interrupted(f"stopped by {signal.Signals(signum).name}", signum)

    previous = {sig: signal.signal(sig, handler) for sig in signals}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
