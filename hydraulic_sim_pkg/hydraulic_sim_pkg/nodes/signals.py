"""Signals around a compile (ROS-free: the launcher uses it too)."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def killable() -> Iterator[None]:
    """SIGINT and SIGTERM end the process at once inside this block: a numba compile (minutes
    on a cold cache) runs no Python signal handler until it returns, so a stop waited for it
    (SIGTERM to ``ros2 run`` took ~7 min to act); a compile holds nothing that a stop would
    lose. Outside the main thread (no signal handlers there) it changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = (signal.SIGINT, signal.SIGTERM)
    old = {s: signal.getsignal(s) for s in sigs}
    for s in sigs:
        signal.signal(s, signal.SIG_DFL)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
