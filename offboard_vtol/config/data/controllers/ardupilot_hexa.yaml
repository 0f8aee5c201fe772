# Gains for the ArduCopter SITL hexa (ours, docs/law.md §9): tracking.yaml's dynamics for
# 3 kg (forces x 3), attitude gains scaled with the inertia (bundled simulator, actuator
# mode; ArduPilot in GUIDED runs its own attitude loop).
K_R: [3.0, 3.0, 6.0]        # N m
K_omega: [1.0, 1.0, 0.9]    # N m s/rad
ell: 2.1
k_d: 2.0
lambda_1: 1.5               # m/s
lambda_2: 18.0              # N, Prop 2: lambda_2 + D_z < 29.4 N
k_1: 0.8                    # 1/s
k_2: 12.0                   # N s/m
eps: 0.05
planner: static
terms:
  integral: {rate: 1.0, bound: [6.0, 6.0, 7.5]}
  drag_feedforward: true
