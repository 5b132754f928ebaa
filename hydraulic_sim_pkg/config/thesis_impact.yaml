# Seed 000, impact case: a 261 kg steel sphere (0.2 m diameter) dropped 1 m onto a
# 1 m x 1 m x 0.05 m steel plate welded to the piston rod of the vertical reference cylinder
# while it extends. Hertz (Hunt-Crossley) contact from E = 210 GPa, nu = 0.3, R = 0.1 m;
# set impact.model=linear for the thesis' K = 1.07e11 N/m, C = 1.07e9 N s/m.
# The rod is a mechanical TLM link (steel, 50 mm); the exchange step is 0.1 ms so that its
# stiffness Zc/h (8e8 N/m) stays far above the oil column's.
name: thesis_impact
description: Seed 000 impact case (sphere dropped on the plate on the extending rod)
source: seed 000
exchange_step: 1.0e-4
duration: 4.0
initial_pressure: 0 bar gauge

fluid:
  density: 851.8
  kinematic_viscosity: 6.83e-5
  reference_temperature: 40 °C
  temperature: 38 °C
  bulk_modulus: 900 MPa

components:
  command: {type: command, profile: step, amplitude: 10.0, start: 0.2}
  pump:
    type: fixed_pump
    displacement: 7.59e-6
    speed: 1440 rpm
    relief_pressure: 200 bar gauge
    start_time: 0.2
  valve: {type: valve_4_3, flow_coefficient: 7.0e-8, time_constant: 1.0e-4}
  tank: {type: tank, pressure: 0 bar gauge}
  cylinder:
    type: cylinder
    area_a: 5.027e-3
    area_b: 3.063e-3
    stroke: 0.4
    dead_volume_a: 8.0e-4
    dead_volume_b: 8.0e-4
    mass: 30.0              # kg, piston and rod; the plate is in the impact component
    angle: 90.0             # vertical, rod up
    initial_position: 0.05  # m
    initial_pressure: 8.2 bar gauge   # holding the plate's weight
  impact:
    type: impact
    sphere_mass: 261.0
    sphere_radius: 0.1
    drop_height: 1.0
    release_time: 1.0
    plate_mass: 392.5
    youngs_modulus: 210 GPa
    poisson_ratio: 0.3
    restitution: 0.6
    model: hunt_crossley
    contact_step: 2.0e-7
    free_step: 1.0e-4
  sensor:
    type: pressure_transducer
    sample_rate: 10000
    output_rate: 1000
    noise_std: 0.05 bar
    seed: 2

lines:
  - {from: pump.P, to: valve.P, kind: hose, length: 2.0, bore: 12 mm}
  - {from: valve.T, to: tank.T, kind: hose, length: 1.0, bore: 12 mm}
  - {from: valve.A, to: cylinder.A, kind: hose, length: 1.5, bore: 12 mm}
  - {from: valve.B, to: cylinder.B, kind: hose, length: 1.5, bore: 12 mm}
  - {from: cylinder.rod, to: impact.rod, kind: rod, length: 0.05, diameter: 50 mm}

signals:
  - {from: command.u, to: valve.command}
  - {from: cylinder.p_a, to: sensor.pressure, samples: true}

effects:
  coulomb_friction: {enabled: true, coulomb_force: 400.0, static_force: 500.0}
