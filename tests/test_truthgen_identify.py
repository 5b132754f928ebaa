"""Identification on data of the independent truth generator, through real files.

A small subset (two candidates) of what ``bringup_scripts/bench_identify.py --truth lumped``
runs in full: a sensor offset hidden in the lumped-hose truth, written as a logger export,
read back through the HYDAC reader and a channel map, diagnosed with the project's model.
The offset is a quantity any model form must recover (it is the reading, not the physics).
"""

from __future__ import annotations

import sys

import pytest
from conftest import CONFIG_DIR, REPO
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions
from hydraulic_sim_pkg.analysis.identify import run_case, summary
from hydraulic_sim_pkg.sim.config import load_config

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen (numba caches)
    sys.path.insert(0, str(REPO))

from tests.truthgen.source import TruthGenerator


@pytest.mark.slow
def test_a_sensor_offset_in_independent_data_is_fitted_to_its_value(tmp_path):
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml")
    gen = TruthGenerator("lumped", keep=tmp_path)
    opt = DiagnoseOptions(candidates=("sensor_offset", "internal_leakage"))
    case = run_case(cfg, "sensor_offset", seed=5, options=opt, truth=gen)
    assert case.truth == "lumped" and case.hidden_names == ["sensor_offset"]
    assert sorted(p.suffix for p in tmp_path.iterdir()) == [".json", ".txt", ".yaml"]
    hidden, fitted = case.fitted["sensor_offset"]["offset"]
    assert abs(hidden) >= 0.3e5  # drawn across the range, away from the default
    assert fitted == pytest.approx(hidden, rel=0.05)
    assert case.ranks["sensor_offset"] in (1, 2)
    # the noise floors are the logger's: 0.05 bar per 10 kHz sample, on the 1 kHz grid
    assert 0.01e5 < case.noise_floor["cylinder/port_a"] < 0.03e5
    s = summary([case])
    assert s["single"] == 1 and s["top3_percent"] == 100.0
