"""Native libraries of the entry functions (``hydraulic_sim_pkg.native``): built from numba's
cache entry at a process's exit, loaded without numba, refused when stale or foreign, and a
missing one leaves the JIT; the numbers are the JIT's to the bit."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydraulic_sim_pkg.physics import jit

from hydraulic_sim_pkg import native

pytestmark = pytest.mark.skipif(not (jit.JIT and native.ENABLED and shutil.which("gcc")),
                                reason="numba off, or no native libraries on this platform")

# the transducer's compiled pass on a fixed signal (an entry function with a native
# library): prints whether numba was imported, then the outputs' bytes as a hash
SCRIPT = """
import hashlib, sys
import numpy as np
from hydraulic_sim_pkg.physics.transducer import PressureTransducer, TransducerParams
t = PressureTransducer("s", TransducerParams(noise_std=0.05e5, seed=3))
t.initialize(0.0)
p = 1e5 + 150e5 * (1.0 - np.exp(-np.arange(2000) * 1e-4 / 0.02))
raw, out = t.process(p)
raw2, out2 = t.process(p[::-1].copy())
h = hashlib.sha256(b"".join(a.tobytes() for a in (raw, out, raw2, out2))).hexdigest()
print("numba" in sys.modules, h, out.size, out2.size)
"""


def _run(aot_dir: Path, **env) -> list[str]:
    full = {**os.environ, "HYDRIG_AOT_DIR": str(aot_dir), "HYDRIG_JIT": "1", **env}
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=full, text=True,
                         capture_output=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_built_at_exit_then_loaded_without_numba_with_the_jits_numbers(tmp_path):
    jit_only = _run(tmp_path / "off", HYDRIG_AOT="0")
    assert jit_only[0] == "True" and not (tmp_path / "off").exists()
    first = _run(tmp_path)  # no library yet: the JIT, and the library linked at exit
    assert first[0] == "True" and first[1:] == jit_only[1:]
    libs = sorted(tmp_path.glob("physics.transducer.transducer_chunk-*.so"))
    assert len(libs) == 1
    second = _run(tmp_path)  # the library: no numba imported, the same bits
    assert second == ["False", *jit_only[1:]]


def test_a_broken_library_leaves_the_jit_and_is_built_again(tmp_path):
    first = _run(tmp_path)
    (lib,) = tmp_path.glob("physics.transducer.transducer_chunk-*.so")
    lib.write_bytes(b"not a library")
    again = _run(tmp_path)  # refused at load: the JIT, the same numbers
    assert again == first
    assert _run(tmp_path) == ["False", *first[1:]]  # linked again at the exit before


def test_a_stale_or_foreign_library_is_refused(tmp_path):
    _run(tmp_path)
    (lib,) = tmp_path.glob("physics.transducer.transducer_chunk-*.so")
    args = (np.zeros(4), 1.0, 0.5, np.zeros(1), 1.0, 0.0, 0.0, np.zeros(0), 0.0, 1.0, 1.0,
            np.ones(1), np.zeros(0), False, 0, 1, np.zeros(4), np.zeros(4), np.zeros(4))
    name = "physics.transducer.transducer_chunk"
    env_dir = os.environ.get("HYDRIG_AOT_DIR")
    os.environ["HYDRIG_AOT_DIR"] = str(tmp_path)
    try:
        native._LOADED.clear()
        assert native.load(name, args, jit._stamp()) is not None  # this stamp: built above
        native._LOADED.clear()
        # another kernel-sources stamp (an edited kernel): another name, not found
        assert native.load(name, args, "0" * 64) is None
        # the library copied to the name of another stamp: its own key is checked at load
        k = native.key(name, native.type_key(args), "1" * 64)
        fake = native.library_path(name, k, "1" * 64)
        shutil.copy(lib, fake)
        shutil.copy(f"{lib}.meta", f"{fake}.meta")
        native._LOADED.clear()
        assert native.load(name, args, "1" * 64) is None
        # other argument types (an int array where floats were): another key, not found
        other = (np.zeros(4, dtype=np.int64), *args[1:])
        assert native.load(name, other, jit._stamp()) is None
    finally:
        native._LOADED.clear()
        if env_dir is None:
            os.environ.pop("HYDRIG_AOT_DIR", None)
        else:
            os.environ["HYDRIG_AOT_DIR"] = env_dir


def test_the_type_key_is_numbas_reading_of_the_arguments():
    numba = jit.setup()
    ro = np.zeros(3)
    ro.flags.writeable = False
    values = [None, True, 3, 2.5, np.int64(4), np.float64(1.0), np.zeros((2, 3)),
              np.zeros((2, 3), order="F"), np.zeros((4, 4))[:, 1], np.zeros((3, 1)), ro,
              np.zeros(0), np.zeros((0, 1)), np.zeros((2, 2, 2), dtype=np.int64),
              np.zeros(3, dtype=np.uint64),
              (np.zeros(2), None, (1, 2.0)), ()]
    for v in values:
        assert native.type_key((v,)) == native.numba_type_key(numba.typeof(v)), v
    assert native.type_key((np.zeros(2, dtype=np.float32),)) is None  # not covered: JIT
    assert native.type_key(("text",)) is None
    # the flattened slots: an array is 5 + 2 * ndim slots, None one, an empty tuple none
    assert native.slot_kinds((np.zeros((2, 3)), None, (), 1, 2.0, True)) == "ppiipiiii" + "pidb"


SIMULATE = """
import json, sys
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.simulate import simulate_config
res, m = simulate_config(load_config(sys.argv[1]), 0.5)
keep = {k: v for k, v in m.items()
        if k not in ("wall_time_s", "real_time_factor", "process_time_s")}
print("numba" in sys.modules, json.dumps(keep, sort_keys=True))
"""


# the HIL testbed's metrics drive its flow controller and pump (``sim.hil``) in one entry
# function with a library of its own (``FlowController.drive``), not step by step from Python
@pytest.mark.parametrize("config", ["thesis_rig.yaml", "thesis_impact.yaml",
                                    "telescopic_rig.yaml", "hil_testbed.yaml"])
def test_a_warm_simulate_imports_no_numba_and_gives_the_jits_numbers(tmp_path, config):
    from conftest import CONFIG_DIR

    def run(**env) -> tuple[str, str]:
        full = {**os.environ, "HYDRIG_AOT_DIR": str(tmp_path), "HYDRIG_JIT": "1", **env}
        out = subprocess.run([sys.executable, "-c", SIMULATE, str(CONFIG_DIR / config)],
                             env=full, text=True, capture_output=True, timeout=900)
        assert out.returncode == 0, out.stderr
        flag, metrics = out.stdout.split(" ", 1)
        return flag, metrics

    jit_flag, jit_metrics = run(HYDRIG_AOT="0")
    assert jit_flag == "True"
    assert run() == ("True", jit_metrics)  # the JIT; the libraries linked at exit
    assert run() == ("False", jit_metrics)  # the libraries: numba never imported
