# The paper's hexacopter with rotors tilted by alpha = 20 deg (Simulation B).
# Values marked (ours) are not given by the paper (docs/law.md §4).
name: hexa_tilt20
mass: 1.0                       # kg (paper)
inertia: [0.008, 0.008, 0.016]  # kg m^2, principal axes (paper)
theta_M_deg: 10.0               # deg, force cone theta_M = sigma alpha, sigma = 0.5 (paper)
rotors:
  count: 6
  arm_length: 0.25              # m (ours)
  tilt_deg: 20.0                # deg, alpha (paper)
  tilt_pattern: alternating     # alpha_i = (-1)^(i+1) alpha (docs/law.md §4)
  k_f: 1.0e-5                   # N/(rad/s)^2 (ours)
  k_tau: 1.6e-7                 # N m/(rad/s)^2 (ours)
  omega_max: 700.0              # rad/s (ours): 4.9 N per rotor
  time_constant: 0.05           # s, first-order rotor lag tau_p (paper)
aero:
  D_a: [0.04, 0.04, 0.02]       # N m s/rad, rotational damping (paper)
  c_d: 0.01                     # kg/m, body drag (paper, eq:drag)
  c_I: 0.05                     # N^0.5 s/m, induced drag (paper, eq:drag)
