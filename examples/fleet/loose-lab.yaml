# loose's 20 robots in a 5 m arena (0.1 m a world unit), a policy step every 0.4 s: the
# wall-time fleet `mcaa fleet-sim` simulates, and the one the fleet tests and tables drive.
scenario: loose
frame: { id: map, origin: [0.0, 0.0], metres_per_unit: 0.1, yaw: 0.0 }
step_period: 0.4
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
  unicycle: { linear: 1.5, angular: 8.0, linear_accel: 6.0, angular_accel: 40.0 }
  holonomic: { linear: 1.5, linear_accel: 6.0 }
safety: { geofence: [[0.0, 0.0], [5.0, 5.0]], min_separation: 0.02, pose_timeout: 0.3 }
pois: { seed: 5000000 }
