# The seed 000 rig's telescopic cylinder on its own, driven by the rig's gear pump and 4/3
# valve: three nested stages, vertical, lifting a load and lowering it again. The thesis
# gives no dimensions for it; the stages are those this project assumes for it everywhere
# (the defaults of the telescopic_coupling effect: 9.5, 2.5 and 2.0e-3 m^2 over 0.10, 0.15
# and 0.15 m). Stage sequence (physics/telescopic.py): extending, the largest area moves
# first (it needs the least pressure), then the next; lowered by the load through A->T, the
# smallest gives way first. At each change the pressure steps by m g (1/A_k+1 - 1/A_k) and
# the speed by Q (1/A_k+1 - 1/A_k): the signature a logger trace shows.
name: telescopic_rig
description: Seed 000 pump and valve driving the three-stage telescopic cylinder (lift, hold, lower)
source: seed 000 (pump, valve, fluid); stage dimensions as telescopic_coupling's
exchange_step: 1.0e-3
duration: 24.0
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
    profile: sequence       # lift at full opening, hold, lower at -3 V through A->T
    times: [0.0, 0.5, 10.5, 11.5]
    values: [0.0, 10.0, 0.0, -3.0]
  pump:
    type: fixed_pump
    displacement: 7.59e-6   # m^3/rev, as thesis_rig: 10.93 L/min at 1440 rpm
    speed: 1440 rpm
    start_time: 0.5
    relief_pressure: 200 bar gauge
    relief_gradient: 1.0e-9
  valve:
    type: valve_4_3         # port B unused: a single-acting cylinder (B is closed)
    flow_coefficient: 7.0e-8    # m^3/(s V Pa^0.5), seed 000
    time_constant: 1.0e-4       # s, seed 000
  tank:
    type: tank
    pressure: 0 bar gauge
  tele:
    type: telescopic_cylinder
    stage_areas: [9.5e-3, 2.5e-3, 2.0e-3]   # m^2, largest first
    stage_strokes: [0.10, 0.15, 0.15]       # m, 0.40 m in all
    dead_volume: 2.0e-4     # m^3
    mass: 500.0             # kg, stages and load, lumped
    angle: 90.0             # vertical, rod up
    initial_pressure: 0 bar gauge
  sensor:
    type: pressure_transducer   # 0-600 bar at 10 kHz, as on the thesis rig
    sample_rate: 10000
    output_rate: 1000
    noise_std: 0.05 bar
    seed: 1

lines:
  - {from: pump.P, to: valve.P, kind: hose, length: 2.0, bore: 12 mm}
  - {from: valve.T, to: tank.T, kind: hose, length: 1.0, bore: 12 mm}
  - {from: valve.A, to: tele.A, kind: hose, length: 1.5, bore: 12 mm}

signals:
  - {from: command.u, to: valve.command}
  - {from: tele.p_a, to: sensor.pressure, samples: true}

effects:   # seal friction of the stages (assumed; the thesis measured none for this cylinder)
  coulomb_friction: {enabled: true, coulomb_force: 200.0, static_force: 300.0}
  viscous_friction: {enabled: true, coefficient: 2.0e+4}
