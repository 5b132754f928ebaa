"""The component kinds the compiled loops step, with each kind's outputs and inputs.

ROS-free and free of the loops: it imports only the components' output and input layouts
(``physics.*``: ``PUMP_OUT``, ``VPUMP_IN``, ...), so ``sim.compiled`` (the in-process loop)
and ``sim.node_loop`` (a graph node's block) read one table and neither imports the other.
"""

from __future__ import annotations

from ..physics.cylinder import CYLINDER_OUT
from ..physics.emulated_cylinder import EMU_IN, EMU_OUT
from ..physics.flow_controller import FCTRL_IN, FCTRL_OUT
from ..physics.impact import IMPACT_OUT
from ..physics.pressure_controller import PCTRL_IN, PCTRL_OUT
from ..physics.pump import PUMP_OUT
from ..physics.ram_cylinder import RAM_OUT
from ..physics.sampled_sensor import SENSOR_IN, SENSOR_OUT
from ..physics.tank import TANK_OUT
from ..physics.telescopic import TELE_OUT
from ..physics.tube import TUBE_OUT
from ..physics.valve import VALVE_OUT
from ..physics.variable_pump import VPUMP_IN, VPUMP_OUT

#: the kinds of component the in-process loop steps, in the order of its ``recs`` (their
#: output records); the node block steps the same without the ram cylinder and the tube
KINDS = ("command", "pump", "valve", "tank", "cylinder", "telescopic", "impact",
         "ram_cylinder", "tube", "variable_pump", "sampled_sensor", "pressure_controller",
         "flow_controller", "emulated_cylinder")
#: each kind's outputs (the columns of its record)
OUTS: dict[str, tuple[str, ...]] = {
    "command": ("u",), "pump": PUMP_OUT._fields, "valve": VALVE_OUT._fields,
    "tank": TANK_OUT._fields, "cylinder": CYLINDER_OUT._fields,
    "telescopic": TELE_OUT._fields, "impact": IMPACT_OUT._fields,
    "ram_cylinder": RAM_OUT._fields, "tube": TUBE_OUT._fields,
    "variable_pump": VPUMP_OUT._fields, "sampled_sensor": SENSOR_OUT._fields,
    "pressure_controller": PCTRL_OUT._fields, "flow_controller": FCTRL_OUT._fields,
    "emulated_cylinder": EMU_OUT._fields}
#: each kind's inputs (its slots on the input board); a kind not named has none
INS: dict[str, tuple[str, ...]] = {
    "valve": ("command",), "variable_pump": VPUMP_IN._fields,
    "sampled_sensor": SENSOR_IN._fields, "pressure_controller": PCTRL_IN._fields,
    "flow_controller": FCTRL_IN._fields, "emulated_cylinder": EMU_IN._fields}
