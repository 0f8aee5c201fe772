# The paper's circle (radius 1 m, the Omega ramp of docs/law.md §5) 3 m up, flown by PX4's
# SIH quadrotor with the tracking terms: offboard-vtol fly against PX4 v1.15 SITL
# (airframe 10040 sihsim_quadx) or the bundled simulator with this vehicle.
name: px4_sih_circle
description: "The paper's circle 3 m up on PX4's SIH quadrotor, tracking gains and terms"
vehicle: ../vehicles/px4_sih_quad.yaml
controller: ../controllers/px4_sih_quad.yaml
trajectory:
  type: circle
  center: [0.0, 0.0, 0.0]
  radius: 1.0
  omega_1: 1.0740047
  omega_2: 1.2813876
  t_s: 13.390116
  T_r: 14.052452
  phase: product
  yaw_deg: 0.0
duration: 40.0
fly:
  offset: [0.0, 0.0, 3.0]       # m from home
