# The design space of a tilted hexacopter: rotor tilt alpha and force cone theta_M against the
# paper's circle speed Omega_2 (Simulation B's vehicle, law and circle, no mismatch). Where does
# the dynamic planner keep the force in the cone and the position error small?
# vtol-sim campaign configs/campaigns/design_space.yaml
name: design_space
description: "Tilt alpha x cone theta_M x circle speed Omega_2 on Simulation B (grid, no mismatch)"
scenario: ../scenarios/paper_sim_b.yaml
duration: 40.0
settle_s: 5.0
runs: 1                         # one run per grid point (nothing is random)
chunk: 5
parameters:
  vehicle.theta_M_deg: {grid: [4.0, 6.0, 8.0, 10.0, 12.0]}
  trajectory.omega_2: {linspace: [0.8, 1.6, 9]}
  vehicle.rotors.tilt_deg: {grid: [15.0, 20.0, 25.0, 30.0]}
pass:
  max_ex_m: 0.5
