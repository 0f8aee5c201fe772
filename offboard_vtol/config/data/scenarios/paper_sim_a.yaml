# Simulation A of the paper: coplanar hexacopter, static attitude planner, level attitude
# desired (R_d = I) on the paper's circle (docs/law.md) (never compatible: Definition 1).
name: paper_sim_a
description: "Paper Simulation A: alpha = 0, static planner"
vehicle: ../vehicles/hexa_coplanar.yaml
controller: ../controllers/paper.yaml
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
paper_metrics: true             # summaries report the paper's own numbers (theta_v at 21 s, ...)
fly:                            # how offboard-vtol flies it on a vehicle (the paper's circle is at z = 0)
  offset: [0.0, 0.0, 2.0]       # m, ENU from home: the circle is flown 2 m up
