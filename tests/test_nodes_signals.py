"""A stop during a compile ends the process at once (``nodes.signals.killable``)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

CHILD = """
import signal, sys, time
from hydraulic_sim_pkg.nodes.signals import killable
flag = []
signal.signal(signal.SIGTERM, lambda *a: flag.append(1))  # as the nodes' Stop does
print("in" if sys.argv[1] == "killable" else "plain", flush=True)
if sys.argv[1] == "killable":
    with killable():
        time.sleep(30)  # stands in for a numba compile, which runs no handler until done
else:
    time.sleep(30)  # the handler runs, the sleep goes on (PEP 475)
"""


@pytest.mark.parametrize("mode", ["killable", "plain"])
def test_sigterm_inside_killable_ends_the_process_at_once(mode: str) -> None:
    p = subprocess.Popen([sys.executable, "-c", CHILD, mode], stdout=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline().strip() in ("in", "plain")
        time.sleep(0.2)
        p.send_signal(signal.SIGTERM)
        try:
            rc = p.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            rc = None
    finally:
        p.kill()
        p.wait()
    if mode == "killable":
        assert rc == -signal.SIGTERM
    else:
        assert rc is None  # a Python handler alone waits for the blocking call


def test_killable_restores_the_handlers() -> None:
    from hydraulic_sim_pkg.nodes.signals import killable

    def mine(*_a: object) -> None:
        pass

    old = signal.signal(signal.SIGTERM, mine)
    try:
        with killable():
            assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, old)
