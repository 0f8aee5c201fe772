# The paper's gains (Section VI) with the terms beyond the paper on (docs/law.md §9).
# lambda_2 = 9 N leaves m g - lambda_2 = 0.81 N for the vertical integral (Prop 2).
K_R: [0.6, 0.6, 1.4]
K_omega: [0.2, 0.2, 0.2]
ell: 2.1
k_d: 2.0
lambda_1: 1.0
lambda_2: 9.0
k_1: 0.06
k_2: 9.0
eps: 0.05
planner: auto
terms:
  integral:
    rate: 1.0               # 1/s
    bound: [2.0, 2.0, 0.75] # N, D_z < m g - lambda_2 = 0.81 N
  drag_feedforward: true
