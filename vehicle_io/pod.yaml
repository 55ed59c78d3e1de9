# chicken-traffic ros-bridge --config vehicle_io/pod.yaml
# The OpenPodcar2 pod as in Soni and Fox: nav2 on ROS 2 Humble, its yolov8_ros fork's 3D detections in the map frame,
# rtabmap's odometry. vehicle_io/launch/pod_chicken.launch.py starts the node with this file.
# Every key is optional; missing ones take the defaults (vehicle_io.config.default_config()).
topics:
  pose: /localization_pose              # geometry_msgs/PoseWithCovarianceStamped, map frame
  plan: /plan                           # nav_msgs/Path from nav2's planner
  cmd_vel: /cmd_vel                     # geometry_msgs/Twist from nav2's controller
  detections: /yolo/detections_3d       # yolov8_msgs/DetectionArray (the pod's fork of yolov8_ros): bbox3d.center.position
                                        # (vision_msgs/Detection3DArray with pedestrian_source: detections)
  detections_speed: /yolo/detections_speed  # yolov8_msgs/DetectionArray with velocities, paired by tracking id
  people: /people                       # people_msgs/People, with pedestrian_source: people
  odom: /rtabmap_odom                   # nav_msgs/Odometry: the pod's measured speed (speed_source: odometry)
  cmd_vel_out: /cmd_vel_chicken_modulated   # remap the motor driver's input here
  game_info: /chicken_game_info         # pod2_msgs/GameInfo
  marker: /chicken_conflict_marker      # visualization_msgs/Marker at the conflict point
  status: /chicken_game_status          # std_msgs/String, JSON: why no game, error and drop counts, the envelope
  diagnostics: /diagnostics             # diagnostic_msgs/DiagnosticArray: the envelope's state (OK/WARN/ERROR/STALE)
pedestrian_source: yolov8  # the pod's yolov8_msgs; detections: vision_msgs/Detection3DArray; people: people_msgs/People
pedestrian_class_names: [person]  # yolov8 class_name values that are pedestrians; empty: every detection
speed_slop: 0.5           # s; a /yolo/detections_speed velocity pairs with a detection of its id stamped this close,
                          # else (that topic silent this long) the node estimates the velocity from the positions
speed_source: odometry    # the envelope's pod speed: /rtabmap_odom's |(vx, vy)|; commanded: the node's last output
odom_timeout: 0.5         # s; older odometry, none, or rtabmap's lost-odometry message (variance 9999): the node stops the pod
map_frame: map
update_period: 0.5        # s between decisions; each holds until the next
pedestrian_timeout: 1.0   # s; an older track: no game (FAST)
perception_timeout: 1.0   # s; no pedestrian message (an empty one counts) this long: the node stops the pod;
                          # and the envelope treats a track unseen this long as still there, grown by FAST x its age
pose_timeout: 1.0         # s; an older pose counts as no pose: the node stops the pod
plan_timeout: 5.0         # s; an older plan: the node stops the pod (nav2's default behaviour tree replans at 1 Hz)
cmd_vel_timeout: 0.5      # s without nav2's cmd_vel: the zero Twist once, then nothing, as twist_mux and nav2's velocity smoother
stamp_tolerance:          # s a header stamp may differ from the node's clock; beyond it a message is dropped and counted
  future: 0.2             # clock skew between machines
  past: 1.0               # detector and localisation latency
discovery_timeout: 5.0    # s after start-up; a subscribed topic still without a publisher of its type: one ERROR
watchdog_timeout: 1.5     # s without a decision tick: the watchdog publishes the zero Twist and an ERROR on /diagnostics
velocity_smoothing: 0.5   # weight of the newest velocity estimate per track (1 = raw)
track_gate: 1.0           # m; a detection without an id continues the nearest anonymous track this close
pedestrian_classes: []    # vision_msgs hypothesis class_ids (pedestrian_source: detections), e.g. ["person"]; empty: every detection
safety: envelope          # envelope: the safety envelope caps every command; none: the game alone (the paper's pure model)
envelope:                 # chicken_traffic.safety on the pod; the numbers are placeholders until measured on the pod
  comfort_decel: 0.5      # m/s^2, the pod's ordinary braking: the envelope brakes so when that still stops it in time
  max_decel: 1.0          # m/s^2, the most its brakes give (an emergency stop); at least comfort_decel
  stop_margin: 0.3        # m; a braking pod aims to stand this far before the conflict zone
  band_margin: 0.3        # m; widens the band the pod sweeps across a pedestrian's path (personal space)
  reaction: null          # s from a decision to the wheels (add the detector's latency); null: update_period
  assumption: walking     # walking: nobody moves toward the pod's path faster than FAST; worst-case: RSS-like
vehicle:                  # the pod's body, m
  length: 1.5
  width: 0.9
  front: 0.75             # from the pose (/localization_pose's point) to the front bumper along the pod
pedestrian_radius: 0.25   # m, a person's body around the detected centre
controller:               # chicken_traffic.ChickenController settings
  u_crash: 100.0          # the pod's crash penalty (s)
  vehicle_fast_speed: 0.2 # m/s, the pod's limit
  pedestrian_fast_speed: 0.4
  vehicle_box: 0.08       # m
  pedestrian_box: 0.2     # m
  seed: null              # null: random, recorded in --record files
