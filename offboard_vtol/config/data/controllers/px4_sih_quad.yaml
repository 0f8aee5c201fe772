# Gains for the PX4 SIH quadrotor (ours, docs/law.md §9): tracking.yaml's translational
# gains (the same 1 kg), attitude gains scaled with SIH's inertia (used by the bundled
# simulator and actuator mode; PX4 in attitude mode runs its own attitude loop).
K_R: [1.9, 1.9, 2.6]        # N m
K_omega: [0.6, 0.6, 0.4]    # N m s/rad
ell: 2.1
k_d: 2.0
lambda_1: 1.5               # m/s
lambda_2: 6.0               # N
k_1: 0.8                    # 1/s
k_2: 4.0                    # N s/m
eps: 0.05
planner: static
terms:
  integral: {rate: 1.0, bound: [2.0, 2.0, 2.5]}   # 1/s, N: SIH's drag is 1.3 N at 1.3 m/s
  drag_feedforward: true
