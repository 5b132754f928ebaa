# channel map for the synthetic example (logger channel -> rig signal)
channels:
  P1: cylinder/port_a
  s: cylinder/position
  U: valve/command
