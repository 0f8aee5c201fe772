# The gains of the paper, Section VI (Invernizzi, Lovera, Zaccarian).
K_R: [0.6, 0.6, 1.4]        # N m, diagonal of K_R (eq:cont_torque); tr(K_R) I - K_R > 0
K_omega: [0.2, 0.2, 0.2]    # N m s/rad, diagonal of K_omega
ell: 2.1                    # -, force scaling c(R_e) (prop:scaling_funct), > 2
k_d: 2.0                    # 1/s, planner attitude gain (eq:omega_r_des)
lambda_1: 1.0               # m/s, inner saturation level (eq:betadef)
lambda_2: 9.0               # N, outer saturation level
k_1: 0.06                   # 1/s
k_2: 9.0                    # N s/m
eps: 0.05                   # -, projection band: acts on (delta/sqrt(1+eps), delta]
# Not in the paper (ours):
eta: 0.01                   # rad/s, half-width of the smooth ramp h of Proj_G (docs/law.md §3)
planner: auto               # static | dynamic | auto (dynamic iff the vehicle has theta_M > 0)
f_min: 0.1                  # N, |f_d| below this marks the output invalid
