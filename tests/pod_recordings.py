"""A recording of the pod's stack as the node records it, for the tests that replay or fit one."""

from pathlib import Path


def record_pod_run(path: Path) -> Path:
    """3 s at a decision every 0.1 s, seed 3, no envelope (a collision course: the game's own decisions): the pod
    along x at 0.2 m/s, yolov8 pedestrian 42 along y at 0.4 m/s with its reported velocity, rtabmap odometry;
    its inputs, the modulated cmd_vel, game info and status written to ``path`` (MCAP) as the node writes them."""
    from vehicle_io import messages as m
    from vehicle_io.config import default_config
    from vehicle_io.core import ModulatorCore
    from vehicle_io.outputs import game_info, status
    from vehicle_io.recording import McapRecorder

    config = default_config()
    config["controller"]["seed"], config["safety"] = 3, "none"
    core = ModulatorCore(config)
    topics = config["topics"]
    recorder = McapRecorder(path, core.config)

    def take(key: str, message, now: int) -> None:
        core.inputs()[key][1](message, now)
        recorder.write(topics[key], message, now)

    start = 1_700_000_000 * 10**9
    for step in range(30):
        now, t = start + step * 10**8, step * 0.1
        h = m.Header(m.stamp(now), "map")
        take("pose", m.PoseWithCovarianceStamped(h, m.PoseWithCovariance(m.Pose(m.Point(0.2 * t, 0.0, 0.0)))), now)
        take("plan", m.Path(h, [m.PoseStamped(h, m.Pose(m.Point(0.1 * i, 0.0, 0.0))) for i in range(60)]), now)
        person = m.Detection(class_name="person", id="42", bbox3d=m.YoloBoundingBox3D(m.Pose(m.Point(0.6, -1.2 + 0.4 * t, 0.9)), frame_id="map"),
                             velocity=m.Twist(m.Vector3(0.0, 0.4, 0.0)))
        camera = m.Header(m.stamp(now), "camera_color_optical_frame")
        take("detections_speed", m.DetectionArray(camera, [person]), now)
        take("detections", m.DetectionArray(camera, [person]), now)
        take("odom", m.Odometry(m.Header(m.stamp(now), "odom"), "base_link", twist=m.TwistWithCovariance(m.Twist(m.Vector3(0.2, 0.0, 0.0)))), now)
        record = core.decide(now)
        if core.held is not None:
            recorder.write(topics["cmd_vel_out"], core.held, now)
        recorder.write(topics["game_info"], game_info(record, "map"), now)
        recorder.write(topics["status"], status(record), now)
    recorder.close(True)
    return path
