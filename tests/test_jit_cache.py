"""The compile cache follows the source of every kernel, not only the cached function's file.

numba checks only the cached function's own file: a compiled caller kept the old code of a
kernel it calls from another module until ``__pycache__`` was deleted. ``physics.jit`` stamps
every entry with a hash of all kernel modules. Here a temporary copy of the package runs a
compiled function that calls a kernel in another module, then that kernel is edited and the
same function must give the new result (and, unedited, a second process loads the cache).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import hydraulic_sim_pkg

PKG = Path(hydraulic_sim_pkg.__file__).resolve().parent

# the valve's kernel (physics/valve.py) calls the orifice law of physics/orifice.py
SCRIPT = """
import numpy as np
from hydraulic_sim_pkg.physics import jit
from hydraulic_sim_pkg.physics.layout import pack
from hydraulic_sim_pkg.physics.valve import VALVE, VALVE_OUT, VALVE_STATE, ValveParams, valve_step
pt = np.zeros((4, 6))
pt[:, 1], pt[:, 5] = 1e9, 1.0              # P, T, A, B: impedance, connected
pt[:, 0] = (200e5, 1e5, 1e5, 1e5)          # incoming waves
prm = pack(VALVE, ValveParams(), tau=1e-4, overlap=0.0, n_dead=0, decay=0.0,
           vapour_pressure=2e3)
out = np.zeros(len(VALVE_OUT))
valve_step(pt, 0, 1, 2, 3, prm, np.zeros(len(VALVE_STATE)), np.zeros(1), out, 10.0, 1e-3)
print(jit.JIT, repr(float(out[VALVE_OUT.q_pa])), sum(valve_step.stats.cache_hits.values()))
"""


def _run(root: Path) -> list[str]:
    env = {**os.environ, "PYTHONPATH": str(root), "HYDRIG_JIT": "1"}
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, cwd=root, text=True,
                         capture_output=True, timeout=240)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_an_edited_kernel_reaches_its_cached_callers(tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(PKG, root / "hydraulic_sim_pkg",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    first = _run(root)
    assert first[0] == "True"
    again = _run(root)  # unchanged sources: loaded from the disk cache, same number
    assert again[1] == first[1]
    assert int(again[2]) > 0, "the second process did not load the cache"
    orifice = root / "hydraulic_sim_pkg" / "physics" / "orifice.py"
    src = orifice.read_text()
    marker = "    return q if dc > 0.0 else -q\n"
    assert marker in src
    orifice.write_text(src.replace(marker, "    return 0.5 * (q if dc > 0.0 else -q)\n"))
    edited = _run(root)
    assert float(edited[1]) == 0.5 * float(first[1])
