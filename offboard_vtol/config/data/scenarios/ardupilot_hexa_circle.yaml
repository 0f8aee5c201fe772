# The paper's circle (radius 1 m, the Omega ramp of docs/law.md §5) 3 m up, flown by
# ArduCopter's SITL hexa with the tracking terms: offboard-vtol fly against ArduCopter 4.6
# SITL (--model hexa, GUID_OPTIONS 8) or the bundled simulator with this vehicle.
name: ardupilot_hexa_circle
description: "The paper's circle 3 m up on ArduCopter's SITL hexa, tracking gains and terms"
vehicle: ../vehicles/ardupilot_hexa.yaml
controller: ../controllers/ardupilot_hexa.yaml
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
