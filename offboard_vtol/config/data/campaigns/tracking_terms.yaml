# The terms beyond the paper (bounded integral, drag feed-forward, the tracking gains) under the
# robustness campaign's mismatches: compare its table with paper_robustness.yaml's (the paper's law).
# vtol-sim campaign configs/campaigns/tracking_terms.yaml
name: tracking_terms
description: "tracking_sim_b (integral and drag feed-forward) under the mismatches of paper_robustness"
scenario: ../scenarios/tracking_sim_b.yaml
duration: 40.0
settle_s: 5.0
runs: 10000
seed: 1
chunk: 25
parameters:
  sim.mismatch.mass_scale: {uniform: [0.7, 1.3]}
  sim.mismatch.inertia_scale: {uniform: [0.7, 1.3]}
  sim.mismatch.com_offset[0]: {uniform: [-0.02, 0.02]}
  sim.mismatch.com_offset[1]: {uniform: [-0.02, 0.02]}
  sim.mismatch.wind[0]: {uniform: [0.0, 3.0]}
  sim.mismatch.gust_std: {uniform: [0.0, 0.5]}
  sim.mismatch.rotor_tau_scale: {log_uniform: [0.5, 2.0]}
  sim.mismatch.noise.position: {uniform: [0.0, 0.005]}
  sim.mismatch.noise.rate: {uniform: [0.0, 0.01]}
pass:
  max_ex_m: 1.0
  max_theta_c_deg: 10.5
