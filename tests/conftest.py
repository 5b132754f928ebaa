"""Shared test set-up: paths to the repository's configs and data, DDS kept on loopback."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO / "hydraulic_sim_pkg" / "config"
BAGS_DIR = REPO / "bags"


@pytest.fixture
def config_dir() -> Path:
    return CONFIG_DIR
