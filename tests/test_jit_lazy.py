"""physics.jit's start-up parts: kernels as placeholders until needed, null laws on demand."""

from __future__ import annotations

import subprocess
import sys

import pytest
from hydraulic_sim_pkg.physics import jit

pytestmark = pytest.mark.skipif(not jit.JIT, reason="numba is off")

# a fresh process: what importing the compiled runner makes, and what materialize_all binds
SCRIPT = """
import sys
from hydraulic_sim_pkg.physics import jit
from hydraulic_sim_pkg.physics.effects import compiled_law
import hydraulic_sim_pkg.sim.compiled as C
import hydraulic_sim_pkg.physics.kernels as K
made = sum(lk._disp is not None for lk in jit._LAZY)
print(len(jit._LAZY), made, compiled_law._NULL is None, C._NO_F is None,
      isinstance(K.cylinder_substeps, jit.LazyKernel))
jit.materialize_all()
left = [f"{n}.{k}" for n, m in list(sys.modules.items()) if n.startswith("hydraulic_sim_pkg")
        for k, v in vars(m).items() if isinstance(v, jit.LazyKernel)]
print(len(left), type(K.cylinder_substeps).__name__, K.cylinder_substeps is jit._LAZY[
    [lk.__name__ for lk in jit._LAZY].index("cylinder_substeps")]._disp)
"""


@pytest.mark.skipif(not jit.lazy_ok(), reason="no quick-loading disk cache: kernels are eager")
def test_import_makes_no_dispatcher_and_materialize_binds_them_all():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                         check=True, timeout=120).stdout.split()
    n, made, no_null, no_f, lazy = out[:5]
    assert int(n) > 40 and made == "0"  # the kernels are placeholders after import
    assert no_null == "True" and no_f == "True"  # no null law compiled or loaded
    assert lazy == "True"
    left, kind, same = out[5:]
    assert left == "0"  # every module's placeholder replaced by its dispatcher
    assert kind == "CPUDispatcher" and same == "True"


def test_a_placeholder_calls_and_forwards_like_its_dispatcher():
    from hydraulic_sim_pkg.physics import orifice

    fn = orifice.orifice_flow
    lk = fn if isinstance(fn, jit.LazyKernel) else None
    args = (1e-8, 2e5, 1e9, 1e4)
    want = lk._fn(*args) if lk is not None else fn.py_func(*args)
    assert fn(*args) == pytest.approx(want, rel=1e-15)
    assert callable(getattr(fn, "py_func", None))  # attributes reach the dispatcher
