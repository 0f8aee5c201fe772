# Gains for tracking beyond the paper (ours, docs/law.md §9), for the paper's 1 kg
# hexacopters: the paper's structure and attitude gains, faster position gains
# (k_1 = 0.06 1/s of the paper leaves 1.8 m of offset per newton of unmodelled force),
# and the terms beyond the paper on.
K_R: [0.6, 0.6, 1.4]        # N m (paper)
K_omega: [0.2, 0.2, 0.2]    # N m s/rad (paper)
ell: 2.1                    # - (paper)
k_d: 2.0                    # 1/s (paper)
lambda_1: 1.5               # m/s
lambda_2: 6.0               # N, Prop 2 with the integral: lambda_2 + D_z < m g
k_1: 0.8                    # 1/s
k_2: 4.0                    # N s/m
eps: 0.05                   # - (paper)
planner: auto
terms:
  integral:                 # bounded integral action (eq:int_dyn)
    rate: 1.0               # 1/s, kappa
    bound: [2.0, 2.0, 2.5]  # N, D per world axis (ENU)
    leak_from: 0.8          # -, the smooth leak acts past 0.8 D
  drag_feedforward: true    # f_ff from the vehicle's c_d, c_I (eq:drag_ff)
