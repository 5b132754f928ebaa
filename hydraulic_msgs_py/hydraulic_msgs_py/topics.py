"""Topic names of the contract, and the one table that documents them (see README.md).

Names are relative (no leading ``/``) so that a namespace (``-r __ns:=/rig2``) or a remap
moves a whole rig; ``/clock`` is absolute by ROS convention (a second rig: remap it or
``-p publish_clock:=false``); ``diagnostics`` is relative, one per rig namespace.
"""

from __future__ import annotations

from dataclasses import dataclass

CLOCK = "/clock"
DIAGNOSTICS = "diagnostics"  # relative: /diagnostics at the root, /<ns>/diagnostics per rig
LOCKSTEP_START = "lockstep/start"
LOCKSTEP_READY = "lockstep/ready"  # a node's publisher here says: built, matched, ready
RESIDUAL = "residual/pressure_error"
RECORDER_PROGRESS = "recorder/progress"

JOINT_STATE = "sensor_msgs/msg/JointState"
FLUID_PRESSURE = "sensor_msgs/msg/FluidPressure"
FLOAT64 = "std_msgs/msg/Float64"
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"


def ports_topic(component: str) -> str:
    """Per-step exchange message of ``component`` (JointState)."""
    return f"{component}/ports"


def ports_block_topic(component: str) -> str:
    """The lockstep exchange of ``component`` in blocks of steps (Float64MultiArray)."""
    return f"{component}/ports_block"


def step_topic(component: str) -> str:
    """How far ``component`` has got (Clock: sim time at the end of its latest step), every
    few steps: for the nodes that only wait on its progress (a window)."""
    return f"{component}/step"


#: a lockstep node sends its ``<component>/step`` at a block's end once this many steps
#: have passed since the last (and at the last step)
STEP_EVERY = 10


def samples_topic(component: str, signal: str) -> str:
    """High-rate batch of ``component``'s sampled signal (Float64MultiArray)."""
    return f"{component}/samples/{signal}"


def pressure_topic(sensor: str) -> str:
    """The transducer's (or a real driver's) pressure (FluidPressure)."""
    return f"{sensor}/pressure"


def command_topic(valve: str) -> str:
    """The valve's scalar command [V] (Float64)."""
    return f"{valve}/command"


@dataclass(frozen=True)
class TopicSpec:
    name: str
    msgtype: str
    units: str
    qos: str
    publisher: str
    meaning: str


TOPICS: tuple[TopicSpec, ...] = (
    TopicSpec(
        ports_topic("<component>"), JOINT_STATE,
        "effort Pa or N; velocity m^3/s or m/s; position SI unit of the output", "exchange",
        "every lockstep node, once per component per exchange step while anything subscribes "
        "(the recorder, ros2 topic echo: checked once per block; the lockstep itself reads "
        "ports_block) (not a pure sink such as the transducer, whose FluidPressure is its "
        "progress, nor a hosted tank nobody reads)",
        "One entry per connected port (name = port id; effort = e, velocity = f, positive "
        "into the component; position = NaN) then one per scalar output (name = output name; "
        "position = value; effort = velocity = NaN). header.stamp = sim time at the end of "
        "step k = k * exchange_step (k = round(stamp / exchange_step), steps from 1); "
        "header.frame_id = component name.",
    ),
    TopicSpec(
        ports_block_topic("<component>"), FLOAT64_MULTI_ARRAY,
        "data[0] step, data[1] s, then the values of ports (Pa or N, m^3/s or m/s) and outputs "
        "(SI)", "exchange",
        "every lockstep node, once per component per block of its lookahead (the smallest "
        "whole delay of its lines to other nodes, in exchange steps; 1 when a line is "
        "shorter than two steps)",
        "The lockstep exchange: B steps in one message. layout.dim[0] = (label = steps, size "
        "= B, stride = B*m), dim[1] = (label = the m column names, comma separated: "
        "<port>.e, <port>.f per connected port, then the outputs; size = stride = m), "
        "data_offset = 2; data[0] = first step j0 (step j ends at j * exchange_step), data[1] "
        "= exchange_step; then B rows of m values, row i = step j0 + i.",
    ),
    TopicSpec(
        samples_topic("<component>", "<signal>"), FLOAT64_MULTI_ARRAY,
        "data[0] s, data[1] Hz, samples in the signal's SI unit (Pa)", "exchange",
        "a lockstep node whose sampled output feeds a node in the graph (cylinder p_a), and "
        "the transducer emulator's raw 10 kHz batch on request (sensor/samples/raw)",
        "One batch per block of steps (the producer's lookahead, and as fast as possible at "
        "least 10 steps; in real time per exchange step when the lookahead is 1): "
        "layout.dim[0] = (label = signal, size = stride = n), "
        "layout.data_offset = 2, data[0] = sim time at the start of the block, data[1] = "
        "sample rate, data[2+i] = sample i at data[0] + (i+1)/data[1].",
    ),
    TopicSpec(
        pressure_topic("<sensor>"), FLUID_PRESSURE, "Pa absolute; variance Pa^2",
        "sensor_publish (consumers: sensor_subscribe)",
        "the transducer emulator, or a real driver in its place",
        "The transducer output at its decimated rate (default 1 kHz); header.frame_id = "
        "measuring point (e.g. cylinder.p_a). header.stamp = sample time: sim time from the "
        "emulator; wall-clock time (Unix epoch, at acquisition) from a real driver, which the "
        "monitor and the recorder map to sim time as stamp - lockstep/start.",
    ),
    TopicSpec(
        command_topic("<valve>"), FLOAT64, "V", "sensor_publish",
        "command_node", "Valve command u(t) as applied, one per exchange step while anything "
        "subscribes (the lockstep itself reads the value from command/ports_block).",
    ),
    TopicSpec(
        CLOCK, CLOCK_TYPE, "s (sim time)", "clock", "the clock master (command_node)",
        "Sim time at the end of every clock_every-th exchange step (default 10: 100 Hz at a "
        "1 ms step); use_sim_time nodes follow it. The bag player drives it from the "
        "recorded stamps.",
    ),
    TopicSpec(
        LOCKSTEP_START, FLOAT64, "s (wall clock, Unix epoch)", "exchange",
        "the clock master, once (transient local)",
        "Wall time of sim time 0, in both modes: in real time every node paces step k to "
        "start + k * exchange_step and measures its lag against it; it maps a real driver's "
        "wall-clock stamps to sim time and is the origin of a recorded bag's log times.",
    ),
    TopicSpec(
        LOCKSTEP_READY, FLOAT64, "(none: no message is sent)", "exchange",
        "every lockstep node, once built, warmed up and matched by the recorder",
        "Readiness by presence: the clock master starts the run when every node in its "
        "wait_for_nodes has a publisher on this topic.",
    ),
    TopicSpec(
        step_topic("<component>"), CLOCK_TYPE, "s (sim time)", "progress",
        "the lockstep node of <component>",
        "Sim time at the end of the component's latest step, at a block's end once 10 steps "
        "have passed (and at the last step): what a node that only waits on this "
        "component's progress reads (the command source on its valve, a transducer node on "
        "its cylinder) instead of every block of <component>/ports_block.",
    ),
    TopicSpec(
        RECORDER_PROGRESS, CLOCK_TYPE, "s (sim time)", "progress", "bag_recorder",
        "The latest sim time the recorder holds on every per-step stream of the graph; a "
        "lockstep node with parameter recorder stays within record_window steps of it "
        "(back-pressure, so the bag loses nothing).",
    ),
    TopicSpec(
        RESIDUAL, FLOAT64, "Pa", "sensor_publish", "residual_monitor_node",
        "Measured minus the modelled transducer reading, one per measured sample.",
    ),
    TopicSpec(
        DIAGNOSTICS, DIAGNOSTIC_ARRAY, "key/value strings (ms, Pa, 1)", "diagnostics",
        "every lockstep node (lag, speed), residual_monitor_node (error, alarm)",
        "Relative: /diagnostics at the root, /<ns>/diagnostics per rig. Lockstep status "
        "(step, real-time factor, lookahead; in real time lag p50/p99/max in ms since the last "
        "status, overruns in all and since the last status, overrun_threshold_ms: WARN when "
        "there were overruns) at about 2 Hz and at the end (over the whole run); the "
        "residual monitor's window RMS/max error, noise floor and level OK/WARN/ERROR (WARN "
        "above 4, ERROR above 10 noise floors). header.stamp = sim time.",
    ),
)


def markdown_table() -> str:
    """The README's topic table."""
    rows = ["| topic | type | units | QoS | published by | meaning |",
            "| --- | --- | --- | --- | --- | --- |"]
    for t in TOPICS:
        rows.append(f"| `{t.name}` | `{t.msgtype}` | {t.units} | {t.qos} | {t.publisher} | "
                    f"{t.meaning} |")
    return "\n".join(rows)
