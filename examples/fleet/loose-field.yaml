# loose's 20 robots on a 25 m field (0.5 m a world unit, a 5 m start square), a policy step a
# second, 0.3 m kept between robots: the wall-time fleet the tracking and robustness tables of
# docs/FLEET.md drive (`scripts/fleet-table.sh`). A trained bundle's slots replace the robots.
scenario: loose
frame: { id: map, origin: [0.0, 0.0], metres_per_unit: 0.5, yaw: 0.0 }
step_period: 1.0
control_rate: 20
pose_source: odometry
command: twist
robots:
  - { name: rover0, slot: rover_0, base: unicycle }
  - { name: rover1, slot: rover_1, base: unicycle }
  - { name: rover2, slot: rover_2, base: unicycle }
  - { name: rover3, slot: rover_3, base: unicycle }
  - { name: rover4, slot: rover_4, base: unicycle }
  - { name: rover5, slot: rover_5, base: unicycle }
  - { name: rover6, slot: rover_6, base: unicycle }
  - { name: rover7, slot: rover_7, base: unicycle }
  - { name: rover8, slot: rover_8, base: unicycle }
  - { name: rover9, slot: rover_9, base: unicycle }
  - { name: drone0, slot: drone_0, base: holonomic }
  - { name: drone1, slot: drone_1, base: holonomic }
  - { name: drone2, slot: drone_2, base: holonomic }
  - { name: drone3, slot: drone_3, base: holonomic }
  - { name: drone4, slot: drone_4, base: holonomic }
  - { name: drone5, slot: drone_5, base: holonomic }
  - { name: comms0, slot: comms_0, base: unicycle }
  - { name: comms1, slot: comms_1, base: unicycle }
  - { name: comms2, slot: comms_2, base: unicycle }
  - { name: comms3, slot: comms_3, base: unicycle }
limits:
  unicycle: { linear: 2.5, angular: 8.0, linear_accel: 8.0, angular_accel: 40.0 }
  holonomic: { linear: 2.5, linear_accel: 8.0 }
safety: { geofence: [[0.0, 0.0], [25.0, 25.0]], min_separation: 0.3, pose_timeout: 0.3 }
pois: { seed: 5000000 }
