# Seed 004: hardware-in-the-loop testbed that emulates a cylinder's workport loads on a test
# valve. The "hardware": a supply pump (variable displacement, G_P with dead time) whose
# displacement a PID with Ziegler-Nichols gains, gain switching and a pump-inverse
# feed-forward sets to hold the supply pressure; the test valve (a 4/3 valve standing for
# the seed's four EHPVs); two variable-displacement pump/motors at the workports; pressure
# sensors read over CAN at 100 Hz with a 40 Hz prefilter. The "software": the emulated
# cylinder (mass, load, LuGre seal friction) takes the sensed workport pressures and gives
# the flows that the workport flow controllers make the pumps deliver (A: Ki = 8.5 1/s on
# the measured flow; B: feed-forward only, as in the seed).
#
# The run: the valve opens at 0.2 s, the supply set point steps to 15 MPa gauge at 0.5 s,
# the valve closes slightly at 6 s and opens again at 10 s (seed 004, Fig. 20: a decreased,
# then an increased conductance). `hydrig simulate ... --json` reports the supply pressure
# step response, the disturbance rejection and the flow loop's bandwidth (`hil` block).
# Not in the seed, assumed: pump sizes (28 cc/rev at 1800 rpm), hose volumes, the valve's
# flow coefficient, the emulated cylinder and its load.
name: hil_testbed
description: Seed 004 HIL load-emulation testbed (supply PID, flow-controlled workport pumps, emulated cylinder)
source: seed 004
exchange_step: 1.0e-3
duration: 14.0
initial_pressure: 0 bar gauge

fluid:
  density: 870.0
  kinematic_viscosity: 4.6e-5      # m^2/s, ISO VG 46 at 40 C
  reference_temperature: 40 °C
  temperature: 40 °C
  bulk_modulus: 1.4e9

components:
  valve_command:
    type: command                  # the valve controller's opening command (V)
    profile: sequence
    times: [0.2, 6.0, 10.0]
    values: [4.0, 3.6, 4.0]        # closed slightly at 6 s, opened again at 10 s
  valve:
    type: valve_4_3                # the test valve: P->A (V1) and B->T open for a positive command
    flow_coefficient: 5.75e-8      # m^3/(s V Pa^0.5)
    time_constant: 0.01            # s
  tank:
    type: tank
    pressure: 0 bar gauge
  drain:
    type: tank                     # workport A drains to tank (the seed's V3): P_S's load
    pressure: 0 bar gauge
  supply_pump:
    type: variable_pump
    max_displacement: 45.0e-6      # m^3/rev
    speed: 1800 rpm
    dead_time: 0.07                # s, seed 004: 0.06-0.08
    leak_conductance: 1.0e-12      # m^3/(s Pa)
  supply_sensor:
    type: sampled_sensor           # P_S over CAN: 100 Hz, 40 Hz first-order prefilter
    sample_rate: 100
    prefilter_hz: 40
    initial_value: 101325.0
  supply_controller:
    type: pressure_controller
    setpoint: 15 MPa gauge
    setpoint_before: 0 bar gauge
    step_time: 0.5
    critical_gain_high: 2.0e-12    # Kc1 = 2.0 cc/rev/MPa
    critical_gain_low: 3.5e-12     # Kc2 = 3.5 cc/rev/MPa
    critical_period: 0.385         # s
    switch_displacement: 6.0e-6    # d_TH = 6 cc/rev
    max_displacement: 45.0e-6
  emulated:
    type: emulated_cylinder        # the simulated machine cylinder (software): cap side at
    area_a: 5.027e-3               # the sensed P_S (metered in through V1), rod side emulated
    area_b: 3.063e-3               # by pump_b into workport B, which drains through B->T
    stroke: 1.5
    mass: 200.0                    # kg
    viscous_load: 3.75e6           # N s/m, a digging resistance
    initial_position: 0.05
  pb_sensor: {type: sampled_sensor, sample_rate: 100, prefilter_hz: 40, initial_value: 101325.0}
  qb_sensor: {type: sampled_sensor, sample_rate: 100, prefilter_hz: 40}
  flow_b:
    type: flow_controller          # seed 004, Fig. 21: feed-forward + Ki on the measured flow
    sign: 1.0                      # the pump delivers the rod side's flow
    integral_gain: 8.5             # 1/s, seed 004
    speed: 1800 rpm
    leak_conductance: 1.0e-12
    max_displacement: 28.0e-6
  pump_b:
    type: variable_pump            # workport B emulation pump/motor
    max_displacement: 28.0e-6
    speed: 1800 rpm
    dead_time: 0.07
    leak_conductance: 1.0e-12

# What the testbed measures, for `hydrig compare` and `diagnose` (rig signal -> model
# output): the supply and workport B pressures, the valve command
measured_signals:
  supply/pressure: supply_pump.p
  workport_b/pressure: pump_b.p
  valve/command: valve_command.u

lines:
  - {from: supply_pump.P, to: valve.P, kind: hose, length: 3.0, bore: 37 mm}
  - {from: valve.A, to: drain.T, kind: hose, length: 1.0, bore: 19 mm}
  - {from: valve.B, to: pump_b.P, kind: hose, length: 2.0, bore: 19 mm}
  - {from: valve.T, to: tank.T, kind: hose, length: 1.0, bore: 19 mm}

signals:
  - {from: valve_command.u, to: valve.command}
  - {from: supply_pump.p, to: supply_sensor.value}
  - {from: supply_sensor.value, to: supply_controller.pressure}
  - {from: supply_pump.displacement, to: supply_controller.displacement}
  - {from: supply_controller.displacement_command, to: supply_pump.displacement_command}
  - {from: supply_sensor.value, to: emulated.p_a}
  - {from: pump_b.p, to: pb_sensor.value}
  - {from: pb_sensor.value, to: emulated.p_b}
  - {from: pump_b.q, to: qb_sensor.value}
  - {from: emulated.q_b, to: flow_b.q_ref}
  - {from: qb_sensor.value, to: flow_b.q_meas}
  - {from: pb_sensor.value, to: flow_b.pressure}
  - {from: flow_b.displacement_command, to: pump_b.displacement_command}

effects:
  lugre_friction:                  # seed 004: LuGre seal friction of the emulated cylinder
    enabled: true
    component: emulated
    coulomb_force: 1500.0
    static_force: 2500.0
    stribeck_velocity: 0.01
    bristle_stiffness: 1.0e7
    bristle_damping: 2.0e4
    viscous_coefficient: 5000.0
