# Seed 003: passive master-slave fluid transmission (rehabilitation device test rig).
# Two vertical cylinders joined by 10 in of 1/8 in tubing filled with water; the master's
# mass falls from the top of its stroke and pushes the water that lifts the slave's mass.
# Default: the rolling-diaphragm pair (ControlAir 349-180-00, 0.700 in bore, 0.70 in stroke),
# masses [1400, 500] g (Table 6), at atmospheric pressure (Fig. 23). The other cylinders of
# Table 6 are presets of hydraulic_sim_pkg.sim.transmission (CYLINDERS) and of
# bringup_scripts/bench_master_slave.py, which sweeps the mass pairs and the pre-charge.
#
#   hydrig simulate hydraulic_sim_pkg/config/master_slave.yaml --json
#   hydrig simulate hydraulic_sim_pkg/config/master_slave.yaml --set initial_pressure='20 psi gauge' \
#       --set master.load_mass=1.0 --set slave.load_mass=0.2 --json
#
# The pre-charge is the rig's initial_pressure: the cylinders' chambers (initial_pressure: 0)
# and, for a double-acting cylinder, its rod-side loop (back_pressure: 0) take it.
# Assumed (not in the seed): carriage + piston mass 50 g each (it makes Table 6's [1000, 0]
# and [1400, 500] the seed's "20:1" and "2.5:1"), 1 mL of fittings per cylinder, a tube wall
# that lowers water's 2.2 GPa to 1.61 GPa (wave speed 1270 m/s: each 5 in half of the tube is
# exactly one exchange step, so the lines carry the water column's inertia without rounding),
# loss coefficient 1.5 for the tube's entry and exit, a diaphragm friction of 0.02 N.
name: master_slave
description: Seed 003 passive master-slave transmission, rolling diaphragm, water, 10 in x 1/8 in
source: seed 003
exchange_step: 1.0e-4
duration: 0.6
initial_pressure: 0 psi gauge      # pre-charge: 0, 20, 30, 40 psi gauge in Table 6

fluid:
  density: 998.0                   # kg/m^3, water at 20 C
  kinematic_viscosity: 1.0e-6      # m^2/s, water at 20 C
  reference_temperature: 20 °C
  temperature: 20 °C
  bulk_modulus: 1.61e9             # Pa, water in the tube (see above)
  thermal_expansion: 2.1e-4        # 1/K, water
  vapour_pressure: 2.34e3          # Pa, water at 20 C

components:
  master:
    type: ram_cylinder             # rolling diaphragm: no gap, no leakage
    bore: 0.700 in
    stroke: 0.70 in
    dead_volume: 1.0e-6            # m^3
    load_mass: 1.4                 # kg, calibrated masses
    moving_mass: 0.05              # kg, piston, rod and carriage (assumed)
    angle: 90.0                    # vertical, rod up
    initial_position: 0.70 in      # at the top: the mass falls
    seal_force: 0.02               # N, diaphragm rolling resistance (assumed)
  slave:
    type: ram_cylinder
    bore: 0.700 in
    stroke: 0.70 in
    dead_volume: 1.0e-6
    load_mass: 0.5
    moving_mass: 0.05
    angle: 90.0
    initial_position: 0.0          # at the bottom: the mass is lifted
    seal_force: 0.02
  tube:
    type: tube                     # wall friction and fitting losses of the 10 in tube
    length: 10 in
    bore: 0.125 in
    minor_loss: 1.5

# What the rig measures, for `hydrig compare` and `diagnose` (rig signal -> model output):
# the drawstring encoders of both carriages (seed 003, 3.2.d) and a transducer on the
# master's chamber (not in the seed; the first signal, where compare finds the quiet start)
measured_signals:
  master/port_a: master.p
  master/position: master.x
  slave/position: slave.x

lines:                             # the tube's water column: two 5 in halves
  - {from: master.A, to: tube.A, kind: hose, length: 5 in, bore: 0.125 in}
  - {from: tube.B, to: slave.A, kind: hose, length: 5 in, bore: 0.125 in}

# The effects are off; their entries give the rig's scale, around which `hydrig diagnose`
# searches when it tries them as candidates (the library's defaults are a 400 N seal on
# an 80 mm bore). Attached to the first ram cylinder, the master, unless `component` says.
effects:
  coulomb_friction: {coulomb_force: 0.2, static_force: 0.3}
  seal_pressure_friction: {base_force: 0.1, pressure_coefficient: 1.0e-5}
  stribeck_friction: {coulomb_force: 0.2, static_force: 0.4, viscous_coefficient: 0.5}
  lugre_friction: {coulomb_force: 0.2, static_force: 0.4, bristle_stiffness: 10000.0,
                   bristle_damping: 100.0, viscous_coefficient: 0.5}
  viscous_friction: {coefficient: 1.0}
  end_cushion: {length: 2 mm, damping: 200.0}
