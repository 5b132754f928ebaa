"""Shared test set-up: paths to the repository's configs and data, DDS kept on loopback, a
DDS domain of its own for every test that starts ROS nodes (``ros_env``)."""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO / "hydraulic_sim_pkg" / "config"
BAGS_DIR = REPO / "bags"

# DDS domains for the tests that start ROS nodes, all taken from here. They step from the
# environment's ROS_DOMAIN_ID (read once, at start-up; 1 + pid % 100 if unset) by DOMAIN_STEP,
# modulo 233: the ids 0-232 are the ones a participant can use (UDP port 7400 + 250 id + ...
# stays below 65536). 233 is prime, so one run gets 232 distinct domains, none of them the
# environment's own (a developer's graph on it is left alone). The step keeps apart the runs
# whose environment domains are close: for two bases up to 10 apart, a domain of one is one of
# the other's only 21 or more allocations away (contiguous blocks would overlap at once).
DOMAIN_COUNT = 233
DOMAIN_STEP = 11
BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID") or 1 + os.getpid() % 100) % DOMAIN_COUNT
_allocations = itertools.count(1)


def domain_for(base: int, k: int) -> int:
    """The ``k``-th (k >= 1) test domain of a run whose environment domain is ``base``."""
    return (base + k * DOMAIN_STEP) % DOMAIN_COUNT


def ros_env() -> dict[str, str]:
    """``os.environ`` with loopback discovery and the next domain of this run: every process
    that must see the others gets the same dict; a new call is a new domain."""
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                ROS_DOMAIN_ID=str(domain_for(BASE_DOMAIN, next(_allocations))))


_warmed: list[float] = []


def warm_node_loop() -> float:
    """Compile (or load) the nodes' block loop in this process, once, before a test starts
    a graph: on a cold numba cache (a clean clone) the launcher's own warm-up took 150-250 s
    on a busy 2-core machine, more than a graph test gives its subprocess to run; compiled
    here, the launcher loads it from the disk cache. Returns the seconds the first call
    took."""
    if not _warmed:
        from hydraulic_sim_pkg.sim.node_loop import warm

        _warmed.append(warm())
    return _warmed[0]


@pytest.fixture
def config_dir() -> Path:
    return CONFIG_DIR
