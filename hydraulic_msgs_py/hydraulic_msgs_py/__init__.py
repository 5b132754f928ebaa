"""Topic contract of the hydraulic rig twin: names, QoS profiles and CDR codecs.

``topics`` and ``cdr`` import no ROS code; ``qos`` needs rclpy.
"""

from __future__ import annotations

from .cdr import (
    CdrError,
    JointStateCodec,
    JointStateData,
    SampleBatch,
    SampleBatchCodec,
    clock_cdr,
    decode_clock,
    decode_float64,
    decode_fluid_pressure,
    decode_fluid_pressure_many,
    decode_header_stamp,
    decode_joint_state,
    float64_cdr,
    float64_cdr_many,
    fluid_pressure_cdr,
    fluid_pressure_cdr_many,
    stamp_ns_of_step,
    step_of_stamp,
)
from .topics import (
    CLOCK,
    DIAGNOSTICS,
    LOCKSTEP_READY,
    LOCKSTEP_START,
    RECORDER_PROGRESS,
    RESIDUAL,
    TOPICS,
    command_topic,
    ports_topic,
    pressure_topic,
    samples_topic,
)

__all__ = [
    "CLOCK",
    "DIAGNOSTICS",
    "LOCKSTEP_READY",
    "LOCKSTEP_START",
    "RECORDER_PROGRESS",
    "RESIDUAL",
    "TOPICS",
    "CdrError",
    "JointStateCodec",
    "JointStateData",
    "SampleBatch",
    "SampleBatchCodec",
    "clock_cdr",
    "command_topic",
    "decode_clock",
    "decode_float64",
    "decode_fluid_pressure",
    "decode_fluid_pressure_many",
    "decode_header_stamp",
    "decode_joint_state",
    "float64_cdr",
    "float64_cdr_many",
    "fluid_pressure_cdr",
    "fluid_pressure_cdr_many",
    "ports_topic",
    "pressure_topic",
    "samples_topic",
    "stamp_ns_of_step",
    "step_of_stamp",
]
