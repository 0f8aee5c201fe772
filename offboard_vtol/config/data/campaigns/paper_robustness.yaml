# The paper's robustness claims (Section VI: mass, inertia, centre of mass, wind, rotor lag, noise)
# as a map: Simulation B's vehicle, law and circle, every mismatch drawn at once per run.
# vtol-sim campaign configs/campaigns/paper_robustness.yaml   (make campaign-demo)
name: paper_robustness
description: "Simulation B under mass and inertia +-30 %, a 2 cm centre-of-mass offset, 0-3 m/s wind with gusts, rotor lag x0.5-x2 and sensor noise"
scenario: ../scenarios/paper_sim_b.yaml
duration: 40.0                  # s, the paper's run
settle_s: 5.0                   # s, the metrics count from here
runs: 10000
seed: 1
chunk: 25                       # runs per Dask task
parameters:
  sim.mismatch.mass_scale: {uniform: [0.7, 1.3]}
  sim.mismatch.inertia_scale: {uniform: [0.7, 1.3]}
  sim.mismatch.com_offset[0]: {uniform: [-0.02, 0.02]}      # m, body x
  sim.mismatch.com_offset[1]: {uniform: [-0.02, 0.02]}      # m, body y
  sim.mismatch.wind[0]: {uniform: [0.0, 3.0]}               # m/s, east
  sim.mismatch.gust_std: {uniform: [0.0, 0.5]}              # m/s
  sim.mismatch.rotor_tau_scale: {log_uniform: [0.5, 2.0]}
  sim.mismatch.noise.position: {uniform: [0.0, 0.005]}      # m
  sim.mismatch.noise.rate: {uniform: [0.0, 0.01]}           # rad/s
pass:                           # completed, and
  max_ex_m: 1.0                 # m, after settle_s
  max_theta_c_deg: 10.5         # deg: the force stayed in the cone (theta_M = 10 deg)
