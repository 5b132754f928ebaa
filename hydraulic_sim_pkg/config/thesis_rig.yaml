# The reference rig of seed 000 (telescopic cylinder thesis) at dead load, as the thesis
# modelled it: no telescopic coupling. Fixed-displacement gear pump (15 HP motor, 1440 rpm)
# with a 200 bar relief valve, 4/3 closed-centre solenoid valve, double-acting cylinder
# 80/50/400 mm, HP ENKLO 68 at 38 C, transducer at the cylinder tube inlet (port A).
# The pump is sized so that the full stroke takes 11 s, as the thesis' model did.
# Switch the coupling on with:  --set telescopic_coupling.enabled=true
name: thesis_rig
description: Seed 000 reference rig at dead load (thesis model, no telescopic coupling)
source: seed 000
exchange_step: 1.0e-3
duration: 14.0
initial_pressure: 0 bar gauge

fluid:
  density: 851.8            # kg/m^3, seed 000
  kinematic_viscosity: 6.83e-5   # m^2/s at 40 C
  reference_temperature: 40 °C
  temperature: 38 °C
  bulk_modulus: 900 MPa

components:
  command:
    type: command
    profile: step
    amplitude: 10.0         # V, full opening P->A, B->T
    start: 0.5              # s
  pump:
    type: fixed_pump
    displacement: 7.59e-6   # m^3/rev: 10.93 L/min at 1440 rpm, full stroke in 11 s
    speed: 1440 rpm
    start_time: 0.5         # s, motor switched on with the valve (no pre-charged line)
    relief_pressure: 200 bar gauge
    relief_gradient: 1.0e-9
  valve:
    type: valve_4_3
    flow_coefficient: 7.0e-8    # m^3/(s V Pa^0.5), seed 000
    time_constant: 1.0e-4       # s, seed 000
  tank:
    type: tank
    pressure: 0 bar gauge
  cylinder:
    type: cylinder
    area_a: 5.027e-3        # m^2, 80 mm bore
    area_b: 3.063e-3        # m^2, 80/50 mm annulus
    stroke: 0.4             # m
    dead_volume_a: 8.0e-4   # m^3, seed 000
    dead_volume_b: 8.0e-4
    mass: 30.0              # kg, piston, rod and dead load
    angle: 0.0              # horizontal
    initial_pressure: 0 bar gauge
  sensor:
    type: pressure_transducer   # HDA 4748-H-0600 class, 0-600 bar, HYDAC logger at 10 kHz
    sample_rate: 10000
    output_rate: 1000
    noise_std: 0.05 bar
    seed: 1

lines:
  - {from: pump.P, to: valve.P, kind: hose, length: 2.0, bore: 12 mm}
  - {from: valve.T, to: tank.T, kind: hose, length: 1.0, bore: 12 mm}
  - {from: valve.A, to: cylinder.A, kind: hose, length: 1.5, bore: 12 mm}
  - {from: valve.B, to: cylinder.B, kind: hose, length: 1.5, bore: 12 mm}

signals:
  - {from: command.u, to: valve.command}
  - {from: cylinder.p_a, to: sensor.pressure, samples: true}

effects:
  coulomb_friction: {enabled: true, coulomb_force: 400.0, static_force: 500.0}
  telescopic_coupling: {enabled: false}
