# PX4's SIH quadrotor (airframe 10040 sihsim_quadx, PX4 v1.15 SIH_* defaults), for flying
# offboard-vtol against real PX4 SITL with its built-in physics. Values marked (ours) are
# not SIH parameters but what our rotor model needs to give the same wrench.
name: px4_sih_quad
mass: 1.0                       # kg, SIH_MASS
inertia: [0.025, 0.025, 0.030]  # kg m^2, SIH_IXX, SIH_IYY, SIH_IZZ
theta_M_deg: 0.0                # coplanar rotors
rotors:
  count: 4
  arm_length: 0.28284271        # m: rotors at (+-SIH_L_PITCH, +-SIH_L_ROLL) = (+-0.2, +-0.2) m
  phase_deg: 45.0               # deg, X configuration
  tilt_deg: 0.0
  k_f: 1.0e-5                   # N/(rad/s)^2 (ours)
  k_tau: 2.0e-7                 # N m/(rad/s)^2: SIH_Q_MAX 0.1 N m at SIH_T_MAX
  omega_max: 707.10678          # rad/s: SIH_T_MAX 5 N per rotor
  time_constant: 0.05           # s, SIH_T_TAU
aero:
  D_a: [0.025, 0.025, 0.025]    # N m s/rad, SIH_KDW
  c_d: 0.0                      # kg/m
  c_I: 0.1597                   # N^0.5 s/m (ours): SIH_KDV's linear 1 N/(m/s) at hover, across the rotor axes
