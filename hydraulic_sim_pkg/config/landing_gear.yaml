# Seed 001: retractable landing-gear actuator (bench set-up of the paper's Table 4).
# DC motor + small pump, relief valve, 4/3 closed-centre valve, double-acting cylinder
# 40 / 23.094 mm x 100 mm, load 50 kg plus 299 N drag, MIL-H-5606 fluid.
#
# Design relations (seed 001, eq. 2a/2b):  T_ext = A_p X / Q,  T_ret = (A_p - A_r) X / Q
#   A_p = pi/4 * 0.040^2            = 1.2566e-3 m^2
#   A_r = pi/4 * 0.023094^2         = 4.1888e-4 m^2,  A_p - A_r = 8.3776e-4 m^2 (= 2/3 A_p)
#   Q   = 0.6 L/min = 1.0e-5 m^3/s  ->  T_ext = 12.57 s, T_ret = 8.38 s
# Measured (Table 4): 50-51 bar, 0.6-0.625 L/min, extension 13.7-13.9 s, retraction
# 9.4-9.5 s, "slight deviations due to hydraulic cylinder packing drag friction".
#
# Loads. The cylinder is taken horizontal (the bench of Fig. 12 carries the load on the rod;
# the strut's weight acts through the gear linkage, not along the actuator axis), so the 50 kg
# is inertia only. The 299 N drag (seed 001, eq. 6: 1/2 rho A v^2 at 195 km/h) is modelled as
# a force opposing the motion in BOTH directions, i.e. as `coulomb_friction` with
# F_c = F_s = 299 N (Table 2 adds the drag to the inertia load in one stroke and subtracts it
# in the other; taking it against the motion in both is the sizing worst case, and a
# constant-direction force would make one stroke an overrunning load that this circuit, with
# no counterbalance valve, cannot meter). `load_force` stays 0.
#
# Friction (packing drag). The pump is a flow source: seal friction only raises the
# pressure, and the stroke times change only when that pressure reaches the relief valve and
# part of the pump flow goes to tank over it. So the relief is set at the measured operating
# pressure (50 bar gauge cracking) rather than at the 210 bar system rating, and the
# `seal_pressure_friction` entry below (disabled) is the setting that brings the times
# toward Table 4:
#     hydrig simulate hydraulic_sim_pkg/config/landing_gear.yaml --set seal_pressure_friction.enabled=true
# See the comment at that entry for what it implies and what it cannot reproduce.
name: landing_gear
description: Seed 001 landing-gear actuator, extend then retract (Table 4 bench)
source: seed 001
exchange_step: 1.0e-3
duration: 27.0
initial_pressure: 0 bar gauge

fluid:
  # MIL-H-5606 (MIL-PRF-5606, red petroleum aviation fluid). The seed names the fluid but
  # gives no properties; these are typical values, not from the seed: density ~850 kg/m^3
  # and kinematic viscosity ~14 mm^2/s at 40 C (the specification asks >= 13.2 mm^2/s at
  # 40 C); bulk modulus ~1.4 GPa for a petroleum aviation fluid without air (assumed).
  density: 850.0
  kinematic_viscosity: 1.4e-5
  reference_temperature: 40 °C
  temperature: 40 °C
  bulk_modulus: 1.4 GPa

components:
  command:
    type: command
    profile: sequence
    # extend at 0.5 s (12.6 s ideal, 13.9 s measured), hold at the end stop, retract at 16 s
    times: [0.5, 16.0]
    values: [10.0, -10.0]
  pump:
    type: fixed_pump
    # 0.6 L/min = displacement x speed: 2200 rpm after the gearbox (seed 001, section 4),
    # 2.7273e-7 m^3/rev (0.273 cm^3/rev) -> 1.0e-5 m^3/s
    displacement: 2.72727e-7
    speed: 2200 rpm
    start_time: 0.5
    relief_pressure: 50 bar gauge     # measured operating pressure (Table 4: 50-51 bar)
    relief_gradient: 2.0e-11          # m^3/(s Pa): full pump flow 5 bar above cracking
  valve:
    type: valve_4_3
    # Cv = 7e-8 m^3/(s V Pa^0.5) at 10 V: dp = (1e-5 / 7e-7)^2 = 204 Pa at 0.6 L/min,
    # 460 Pa for the 0.9 L/min leaving the cap side while retracting: negligible
    flow_coefficient: 7.0e-8
    time_constant: 1.0e-4
  tank:
    type: tank
    pressure: 0 bar gauge
  cylinder:
    type: cylinder
    area_a: 1.2566e-3        # m^2, pi/4 * 40^2 mm^2
    area_b: 8.3776e-4        # m^2, pi/4 * (40^2 - 23.094^2) mm^2
    stroke: 0.1              # m
    dead_volume_a: 1.0e-5    # m^3 (10 cm^3: ports and end clearance of a small cylinder)
    dead_volume_b: 1.0e-5
    mass: 50.0               # kg, strut and wheel (seed 001)
    angle: 0.0               # horizontal, see above
    initial_pressure: 0 bar gauge
    load_force: 0.0          # the drag is the coulomb_friction effect below
  sensor:
    type: pressure_transducer
    sample_rate: 10000
    output_rate: 1000
    range_max: 250 bar       # a 0-250 bar transducer on a 210 bar system
    noise_std: 0.02 bar
    seed: 3

lines:
  - {from: pump.P, to: valve.P, kind: hose, length: 0.5, bore: 6 mm}
  - {from: valve.T, to: tank.T, kind: hose, length: 0.5, bore: 6 mm}
  - {from: valve.A, to: cylinder.A, kind: hose, length: 0.5, bore: 6 mm}
  - {from: valve.B, to: cylinder.B, kind: hose, length: 0.5, bore: 6 mm}

signals:
  - {from: command.u, to: valve.command}
  - {from: cylinder.p_a, to: sensor.pressure, samples: true}

effects:
  # the 299 N aerodynamic drag, against the motion in both strokes (see the header)
  coulomb_friction: {enabled: true, coulomb_force: 299.0, static_force: 299.0}
  # Packing drag friction (seed 001's explanation of the slower bench times), disabled by
  # default. With it on (relief cracking at 50 bar, 5 bar override) the run gives (hydrig
  # metrics, 1 mm end tolerance):
  #                         extension      retraction     pump pressure ext / ret
  #   without (drag only)   12.48 s        8.26 s          2.4 / 3.6 bar
  #   with this setting     12.48 s        9.46 s         33.7 / 50.6 bar
  #   Table 4               13.7-13.9 s    9.4-9.5 s      50-51 bar
  # What it shows: a friction force is the same in both strokes, but the retraction pushes
  # on 2/3 of the area, so it needs 1.5 times the pressure and reaches the relief first.
  # 3940 N puts the retraction on the relief (11 % of the flow to tank: 9.46 s) while the
  # extension stays at 34 bar, below cracking, and keeps its ideal 12.5 s. No symmetric
  # friction slows both strokes by ~10 % over one relief valve: that needs the same ~50 bar
  # on both areas, i.e. ~6.3 kN resisting the extension and ~4.2 kN the retraction.
  # 3940 N is also far more than packing drag on a 40 mm bore (typically 1-5 % of the
  # pressure force, 50-300 N here): the bench's 10 % slower strokes point rather to a flow
  # loss in both strokes (pump slip at 50 bar: pump_volumetric_efficiency, or a lower real
  # pump flow) than to friction alone. The timing near the relief is sensitive: +/-10 N
  # moves the retraction by about 0.25 s.
  seal_pressure_friction: {enabled: false, base_force: 3940.0, pressure_coefficient: 0.0}
