"""A plain DDS participant playing nav2, localisation and the detector, for tests and the benchmark.

It shares nothing with the node but the message classes: its own participant (run it in another
process than the node), ROS 2 topic names and default QoS, and it reads the node's outputs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from cyclonedds.domain import DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from vehicle_io.config import default_config
from vehicle_io.messages import (Detection3DArray, DetectionArray, DiagnosticArray, GameInfo, Marker, Odometry, Path, People, PoseWithCovarianceStamped,
                                 String, Twist)
from vehicle_io.transport_cyclone import ROS_DEFAULT_QOS

PEER_WRITES = {"pose": PoseWithCovarianceStamped, "plan": Path, "detections": Detection3DArray, "people": People, "cmd_vel": Twist,
               "odom": Odometry}
YOLOV8_WRITES = {"detections": DetectionArray, "detections_speed": DetectionArray}
"""With ``yolov8=True`` the detector is the pod's: these replace the vision_msgs writer on /yolo/detections_3d."""
PEDESTRIAN_KEYS = ("detections", "detections_speed", "people")
PEER_READS = {"cmd_vel_out": Twist, "game_info": GameInfo, "marker": Marker, "status": String, "diagnostics": DiagnosticArray}


class Peer:
    """Writers for the node's inputs (the pod's yolov8 detector with ``yolov8``, else vision_msgs) and readers for
    its outputs on domain ``domain_id``."""

    def __init__(self, domain_id: int, topics: dict[str, str] | None = None, yolov8: bool = False) -> None:
        topics = topics or default_config()["topics"]
        self.participant = DomainParticipant(domain_id)
        writes = {**PEER_WRITES, **YOLOV8_WRITES} if yolov8 else PEER_WRITES
        self.writers = {key: self._endpoint(DataWriter, topics[key], kind) for key, kind in writes.items()}
        self.readers = {key: self._endpoint(DataReader, topics[key], kind) for key, kind in PEER_READS.items()}

    def _endpoint(self, kind: type, topic: str, message_type: type) -> Any:
        return kind(self.participant, Topic(self.participant, "rt" + topic, message_type, qos=ROS_DEFAULT_QOS), qos=ROS_DEFAULT_QOS)

    def close(self) -> None:
        """Delete every entity now (see :meth:`CycloneTransport.close` for why not at exit)."""
        for entity in [*self.readers.values(), *self.writers.values(), self.participant]:
            entity.__del__()

    def publish(self, key: str, message: Any) -> None:
        self.writers[key].write(message)

    def take(self, key: str) -> list[Any]:
        """Every message received on output ``key`` since the last call."""
        return [s for s in self.readers[key].take(N=1000) if not isinstance(s, InvalidSample)]

    def connected(self, pedestrians: tuple[str, ...] = ("detections",), odometry: bool = False) -> bool:
        """True when the node reads our inputs (the pedestrians' keys ``pedestrians``, odometry if ``odometry``) and we read
        all its outputs."""
        inputs = [key for key in self.writers if (key not in PEDESTRIAN_KEYS or key in pedestrians) and (key != "odom" or odometry)]
        writers = all(self.writers[key].get_publication_matched_status().current_count > 0 for key in inputs)
        readers = all(r.get_subscription_matched_status().current_count > 0 for r in self.readers.values())
        return writers and readers

    def wait_connected(self, timeout_s: float, pedestrians: tuple[str, ...] = ("detections",), odometry: bool = False) -> bool:
        """Wait up to ``timeout_s`` for discovery to match every endpoint the node has (see :meth:`connected`)."""
        return wait_until(lambda: self.connected(pedestrians, odometry), timeout_s)

    def wait_for(self, key: str, accept: Callable[[Any], bool], timeout_s: float) -> Any | None:
        """The first message on output ``key`` that ``accept`` takes, within ``timeout_s`` (else None)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for message in self.take(key):
                if accept(message):
                    return message
            time.sleep(0.005)
        return None


def wait_until(condition: Callable[[], bool], timeout_s: float, poll_s: float = 0.01) -> bool:
    """Poll ``condition`` until it holds or ``timeout_s`` passes; returns whether it held."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(poll_s)
    return condition()
