# Identification experiment on the seed 000 rig: the same cylinder, valve, lines and oil as
# thesis_rig.yaml, a pump three times larger so that one test covers extension to the end of
# stroke, a hold against the relief valve, and retraction (at 4 V, meter-out) in 8.2 s;
# instruments: P1 (port A, the HDA transducer at 10 kHz), P2 (port B), the rod position and the valve command.
# Used by the hidden-effect tests and bringup_scripts/bench_identify.py.
name: thesis_ident
description: Seed 000 rig, identification run (extend, hold at relief, retract)
source: seed 000 (rig); pump and command profile chosen for identification
exchange_step: 1.0e-3
duration: 8.2
initial_pressure: 0 bar gauge

fluid:
  density: 851.8
  kinematic_viscosity: 6.83e-5
  reference_temperature: 40 °C
  temperature: 38 °C
  bulk_modulus: 900 MPa

components:
  command:
    type: command
    profile: sequence
    times: [0.0, 1.0, 5.3, 5.7]
    values: [0.0, 10.0, 0.0, -4.0]
  pump:
    type: fixed_pump
    displacement: 2.277e-5   # m^3/rev: 32.8 L/min at 1440 rpm
    speed: 1440 rpm
    relief_pressure: 200 bar gauge
    relief_gradient: 1.0e-9
    start_time: 1.0
  valve: {type: valve_4_3, flow_coefficient: 7.0e-8, time_constant: 1.0e-4}
  tank: {type: tank, pressure: 0 bar gauge}
  cylinder:
    type: cylinder
    area_a: 5.027e-3
    area_b: 3.063e-3
    stroke: 0.4
    dead_volume_a: 8.0e-4
    dead_volume_b: 8.0e-4
    mass: 30.0
    angle: 0.0
    initial_pressure: 0 bar gauge
  sensor:
    type: pressure_transducer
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
