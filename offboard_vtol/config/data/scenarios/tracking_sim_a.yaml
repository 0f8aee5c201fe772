# Beyond the paper (docs/law.md §9): the vehicle and circle of the paper's Simulation A
# with a heavier vehicle than the law knows (mass x 1.1) in a 1 m/s wind, flown with the
# tracking gains and the integral action and drag feed-forward on. bench/tracking.py
# compares it with the PX4-structure baseline.
name: tracking_sim_a
description: "Beyond the paper: Simulation A's vehicle and circle under 10 % mass error and 1 m/s wind, tracking gains with the integral and drag feed-forward"
vehicle: ../vehicles/hexa_coplanar.yaml
controller: ../controllers/tracking.yaml
trajectory:
  type: circle
  center: [0.0, 0.0, 0.0]       # m
  radius: 1.0                   # m
  omega_1: 1.0740047            # rad/s (docs/law.md, the paper's circle)
  omega_2: 1.2813876            # rad/s
  t_s: 13.390116                # s, start of the Omega ramp
  T_r: 14.052452                # s, length of the ramp
  phase: product                # phi = Omega_d(t) t, as printed
  yaw_deg: 0.0
duration: 40.0                  # s
fly:                            # how offboard-vtol flies it on a vehicle (the paper's circle is at z = 0)
  offset: [0.0, 0.0, 2.0]       # m, ENU from home: the circle is flown 2 m up
sim:
  mismatch:
    mass_scale: 1.1             # the vehicle is 10 % heavier than the law's model
    wind: [1.0, 0.0, 0.0]       # m/s, ENU
