# HYDAC logger channel -> rig signal, for the reference rig.
#
# Keys under `channels` name a logger channel by its label ("A: P1"), its user name ("P1")
# or its device letter ("A"), case-insensitive. Values are rig signal names: lower-case
# words joined by "/", which become ROS topics (/<signal>/pressure for a pressure channel,
# /<signal> otherwise) and the FluidPressure header.frame_id.
#
# The reference rig has one transducer (HDA 4748-H-0600, 0-600 bar) at the cylinder's port A.
channels:
  P1: cylinder/port_a

# When none of the channels above is in the file, its first pressure channel becomes this
# signal (remove the key to make a missing channel an error instead).
first_pressure: cylinder/port_a

# The topic column: where `hydrig compare --model BAG` finds each rig signal in a bag the
# node graph recorded (the topic contract, hydraulic_msgs_py/README.md). Alternatives in a
# list, the first one in the bag is used; a 10 kHz raw batch only for a logger sampling at
# 10 kHz (else the 1 kHz FluidPressure). `TOPIC:NAME` is entry NAME of a JointState.
# `cylinder/port_a/pressure` and `valve/command` are also what `hydrig hydac to-bag` writes.
topics:
  cylinder/port_a: [sensor/samples/raw, sensor/pressure, cylinder/port_a/pressure]
  cylinder/port_b: [cylinder/ports:p_b, cylinder/port_b/pressure]
  cylinder/position: [cylinder/ports:x, cylinder/position]
  valve/command: [command/ports:u, valve/command]
