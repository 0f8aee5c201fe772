# Gains of the simulator's onboard modes (Hold, Position, Takeoff, Land) and of its
# offboard attitude tracking (K_R, K_omega). Not from the paper (ours): the paper's
# position gains (k_1 = 0.06 1/s) are far too slow for holding and landing.
K_R: [0.6, 0.6, 1.4]        # N m (paper)
K_omega: [0.2, 0.2, 0.2]    # N m s/rad (paper)
ell: 2.1
k_d: 2.0                    # 1/s (unused: static planner)
lambda_1: 1.5               # m/s, at most 1.5 m/s toward the target
lambda_2: 6.0               # N, below m g (Prop 2)
k_1: 0.8                    # 1/s
k_2: 4.0                    # N s/m
eps: 0.05
planner: static
