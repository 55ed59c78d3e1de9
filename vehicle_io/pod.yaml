# chicken-traffic ros-bridge --config vehicle_io/pod.yaml
# The OpenPodcar2 pod as in Soni and Fox: nav2 on ROS 2 Humble, YOLOv8 + ByteTrack 3D detections in the map frame.
# Every key is optional; missing ones take the defaults (vehicle_io.config.default_config()).
topics:
  pose: /localization_pose              # geometry_msgs/PoseWithCovarianceStamped, map frame
  plan: /plan                           # nav_msgs/Path from nav2's planner
  cmd_vel: /cmd_vel                     # geometry_msgs/Twist from nav2's controller
  detections: /yolo/detections_3d       # vision_msgs/Detection3DArray (vision_msgs 4), map frame
  people: /people                       # people_msgs/People, with pedestrian_source: people
  cmd_vel_out: /cmd_vel_chicken_modulated   # remap the motor driver's input here
  game_info: /chicken_game_info         # pod2_msgs/GameInfo
  marker: /chicken_conflict_marker      # visualization_msgs/Marker at the conflict point
  status: /chicken_game_status          # std_msgs/String, JSON: why no game, error and drop counts
pedestrian_source: detections   # or people: take positions and velocities from people_msgs/People
map_frame: map
update_period: 0.5        # s between decisions; each holds until the next
pedestrian_timeout: 1.0   # s; an older track counts as no pedestrian
pose_timeout: 1.0         # s; an older pose counts as no pose
plan_timeout: null        # s, or null: nav2 publishes a plan only when it replans
velocity_smoothing: 0.5   # weight of the newest velocity estimate per track (1 = raw)
track_gate: 1.0           # m; a detection without an id continues the nearest anonymous track this close
pedestrian_classes: []    # e.g. ["person"]; empty: every detection is a pedestrian
controller:               # chicken_traffic.ChickenController settings
  u_crash: 100.0          # the pod's crash penalty (s)
  vehicle_fast_speed: 0.2 # m/s, the pod's limit
  pedestrian_fast_speed: 0.4
  vehicle_box: 0.08       # m
  pedestrian_box: 0.2     # m
  seed: null              # null: random, recorded in --record files
