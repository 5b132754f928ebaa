# Seed 002: valve-controlled cylinder with lever feedback (Table I of the paper).
# Linear model of eq. (1)-(4); Ff as a constant load on the piston. The paper does not give
# the step amplitude; 10 mm is used (Ff's effect on the settling time is then < 0.2 %).
# Table I's omega_n and xi are the paper's reported values, kept for comparison only.
name: servo_lever
model: servo_lever
description: Seed 002 lever-feedback hydraulic servo, step response (Table I parameters)
source: seed 002
duration: 1.0               # s

servo:
  lever_a: 0.5                        # m, a (feedback side)
  lever_b: 0.5                        # m, b (input side)
  flow_gain: 0.124                    # m^2/s, Kq
  total_volume: 0.00273               # m^3, V0
  flow_pressure_coefficient: 2.04e-11 # m^3/(Pa s), KL
  bulk_modulus: 1.4e+9                # Pa, beta
  viscous_damping: 40000.0            # N s/m, B
  mass: 2000.0                        # kg, m
  area: 0.00268                       # m^2, A
  friction_force: 300.0               # N, Ff
  leakage_coefficient: 1.495e-11      # m^3/(Pa s), Km
  paper_omega_n: 26.9                 # rad/s, reported, not used by the model
  paper_xi: 1.05                      # reported, not used by the model
  x_step: 0.01                        # m, step of the lever input x
  time_step: 1.0e-4                   # s, output sample interval
