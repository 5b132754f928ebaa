"""sim.node_loop: a graph node's components stepped in compiled blocks give the in-process
run's numbers (every row a node publishes, every transducer sample), in-process, no DDS.

One node hosting the whole rig, in blocks of an odd length (the block boundaries fall
anywhere), against ``sim.runner`` on the Python loop, for the thesis rig, the impact config,
the telescopic config and the seed 004 testbed (its scalar signals between the components
on the node's input board); the split across nodes (remote line ends, rows through the ring)
is held by the graph tests (``test_graph_lockstep``, ``test_graph_configs``).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.nodes.blocks import block_columns
from hydraulic_sim_pkg.nodes.plan import make_plan
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.node_loop import NodeLoop, inner_lines, why_not
from hydraulic_sim_pkg.sim.rig import build_rig
from hydraulic_sim_pkg.sim.runner import run

CASES = {
    "thesis": ("thesis_rig.yaml", 0.8, []),
    "impact": ("thesis_impact.yaml", 0.3, ["impact.release_time=0.05",
                                           "impact.drop_height=0.2"]),
    "tele": ("telescopic_rig.yaml", 0.1, ["exchange_step=1e-4", "pump.start_time=0.02",
                                          "command.times=[0.0, 0.02, 10.5, 11.5]"]),
    # seed 004: the valve opens at 0.2 s, the supply set point steps at 0.5 s
    "hil": ("hil_testbed.yaml", 0.8, []),
}


@pytest.mark.parametrize("name", list(CASES))
def test_one_node_in_blocks_equals_the_python_loop(name: str) -> None:
    config, duration, overrides = CASES[name]
    cfg = load_config(CONFIG_DIR / config, overrides)
    ref = run(load_config(CONFIG_DIR / config, overrides), duration, stream=True,
              engine="python")
    rig = build_rig(cfg)
    h = rig.exchange_step
    n = round(duration / h)
    plan = make_plan(rig, list(rig.components), window=100)
    assert why_not(plan) is None
    block = 7
    loop = NodeLoop(plan, h, n, block, [], 16, [], inner_lines(plan))
    loop.warm_up()
    comps = [c for c in plan.local if c not in loop.sinks]
    got = {c.name: [] for c in comps}
    out = {c.name: [] for c in loop.sinks}
    for k0 in range(0, n, block):
        k1 = min(n, k0 + block)
        loop.step(k0, k1)
        loop.step_sinks(k0, k1)
        for c in comps:
            got[c.name].append(loop.rows(c, k0, k1).copy())
        for c in loop.sinks:
            out[c.name].append(c.samples["out"])
    compared = 0
    for c in comps:
        rows = np.vstack(got[c.name])
        cols = block_columns([p for p, port in c.ports.items() if port.connected],
                             list(c.outputs))
        assert rows.shape == (n, len(cols))
        for i, col in enumerate(cols):
            want = ref.signals[f"{c.name}.{col}"][1:n + 1]
            scale = max(float(np.max(np.abs(want))), 1e-12)
            np.testing.assert_allclose(rows[:, i], want, rtol=1e-9, atol=1e-9 * scale,
                                       err_msg=f"{c.name}.{col}")
            compared += 1
    for c in loop.sinks:
        want = ref.samples[f"{c.name}.out"]
        np.testing.assert_allclose(np.concatenate(out[c.name]), want, rtol=1e-9, atol=1e-3)
        compared += 1
    assert compared > 20
    moved = next((ref.signals[k] for k in ("cylinder.x", "tele.x", "emulated.x")
                  if k in ref.signals), None)
    if moved is not None:  # the run is not at rest: the rod or the stage has moved
        assert float(np.ptp(moved)) > 1e-4
