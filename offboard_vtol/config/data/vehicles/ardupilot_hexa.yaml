# ArduCopter 4.6 SITL's hexa (`sim_vehicle.py --frame hexa`): 3 kg, hovering at
# MOT_THST_HOVER = 0.39 of full thrust (the thrust ArduPilot's GUIDED takes with
# GUID_OPTIONS bit 3). Values marked (ours) are not SITL parameters.
name: ardupilot_hexa
mass: 3.0                       # kg
inertia: [0.04, 0.04, 0.07]     # kg m^2 (ours)
theta_M_deg: 0.0
rotors:
  count: 6
  arm_length: 0.25              # m (ours)
  phase_deg: 30.0               # deg, hexa X
  tilt_deg: 0.0
  k_f: 1.0e-5                   # N/(rad/s)^2 (ours)
  k_tau: 1.6e-7                 # N m/(rad/s)^2 (ours)
  omega_max: 1121.5             # rad/s: 12.58 N per rotor, 75.5 N in all = 3 kg g / 0.39
  time_constant: 0.05           # s (ours)
aero:
  D_a: [0.1, 0.1, 0.06]         # N m s/rad (ours)
  c_d: 0.03                     # kg/m (ours)
  c_I: 0.05                     # N^0.5 s/m (ours)
