"""MCAP recordings of every input and output, as ``ros2 bag record`` writes them.

Profile ``ros2``, schemas ``ros2msg`` (the full definition text, nested types included), messages
``cdr`` (the exact bytes on the wire, encapsulation header included), topics under their ROS 2
names (``/cmd_vel``, not ``rt/cmd_vel``), log time = the node's clock when the message was taken
or published. Foxglove Studio and ``ros2 bag play`` (rosbag2_storage_mcap) open the files as they
are. The node's settings (the seed actually used included) are the metadata record
``chicken_traffic``; ``chicken_traffic_end`` says whether the run ended cleanly.
"""

from __future__ import annotations

import json
import logging
import queue
import struct
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cyclonedds.idl import IdlStruct

from vehicle_io.messages import ROS_TYPES, ros_type_name
from vehicle_io.schemas import message_definition

log = logging.getLogger("vehicle_io")

CONFIG_METADATA = "chicken_traffic"
END_METADATA = "chicken_traffic_end"


class McapRecorder:
    """Writes messages to an MCAP file; ``close(complete)`` finishes it (its index and summary).

    :meth:`write` only serializes and queues: a writer thread does the file work (chunk
    compression takes milliseconds), so recording does not delay the next cmd_vel. The queue
    keeps the order of the calls.
    """

    def __init__(self, path: str | Path, config: dict[str, Any]) -> None:
        from mcap.writer import Writer

        self.path = Path(path)
        self._file = open(self.path, "wb")
        # Small chunks: a run killed without warning loses at most the last 64 kB.
        self._writer = Writer(self._file, chunk_size=64 * 1024)
        self._writer.start(profile="ros2", library="chicken-traffic vehicle_io")
        self._writer.add_metadata(CONFIG_METADATA, {"config": json.dumps(config)})
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.count = 0
        self.lost = 0
        self._queue: queue.SimpleQueue[tuple[str, type[IdlStruct], bytes, int] | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._drain, name="mcap-recorder", daemon=True)
        self._thread.start()

    def _drain(self) -> None:
        while (item := self._queue.get()) is not None:
            topic, message_type, data, log_time_ns = item
            try:
                self._writer.add_message(self._channel(topic, message_type), log_time_ns, data, publish_time=log_time_ns, sequence=self.count + 1)
                self.count += 1
            except Exception as exc:  # noqa: BLE001 -- a full disk must not stop the thread: the queue would grow
                self.lost += 1
                if self.lost == 1:
                    log.error("recording to %s failed, messages are being lost: %s: %s", self.path, type(exc).__name__, exc)

    def _channel(self, topic: str, message_type: type[IdlStruct]) -> int:
        if topic not in self._channels:
            ros_type = ros_type_name(message_type)
            if ros_type not in self._schemas:
                self._schemas[ros_type] = self._writer.register_schema(ros_type, "ros2msg", message_definition(ros_type).encode())
            self._channels[topic] = self._writer.register_channel(topic, "cdr", self._schemas[ros_type])
        return self._channels[topic]

    def write(self, topic: str, message: IdlStruct, log_time_ns: int) -> None:
        """Append ``message`` on ``topic`` (its ROS 2 name) at ``log_time_ns``."""
        self._queue.put((topic, type(message), message.serialize(), log_time_ns))

    def close(self, complete: bool, reason: str = "") -> None:
        """Write what is queued, the end marker and the summary; ``complete`` False marks an interrupted run."""
        self._queue.put(None)
        self._thread.join()
        self._writer.add_metadata(END_METADATA, {"complete": str(complete and not self.lost).lower(), "reason": reason, "messages": str(self.count), "lost": str(self.lost)})
        self._writer.finish()
        self._file.close()


@dataclass(frozen=True)
class RecordedMessage:
    topic: str
    ros_type: str
    log_time_ns: int
    data: bytes

    def decode(self) -> IdlStruct:
        """The message as this package's type (ChickenInputError-free: bytes come from a recording)."""
        return ROS_TYPES[self.ros_type].deserialize(self.data)


@dataclass
class Recording:
    """What :func:`read_recording` found besides the messages."""

    config: dict[str, Any] | None = None
    complete: bool = False
    """The end marker was found (it may precede the last chunk: check ``truncated`` too)."""
    truncated: bool = False


def read_recording(path: str | Path, found: Recording) -> Iterator[RecordedMessage]:
    """The messages of an MCAP file in the order they were written; fills ``found`` on the way.

    A file cut short (the recorder was killed) yields what it holds and sets ``found.truncated``.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, DataEnd, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, Message) and record.channel_id in channels:
                    topic, ros_type = channels[record.channel_id]
                    yield RecordedMessage(topic, ros_type, record.log_time, record.data)
                elif isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                elif isinstance(record, Metadata) and record.name == CONFIG_METADATA:
                    found.config = json.loads(record.metadata["config"])
                elif isinstance(record, Metadata) and record.name == END_METADATA:
                    found.complete = record.metadata.get("complete") == "true"
                elif isinstance(record, DataEnd):
                    return
        except (McapError, EOFError, ValueError, struct.error):
            found.truncated = True


def message_count(path: str | Path) -> int | None:
    """The number of messages from the file's summary; None when it has none (a file cut short)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        try:
            summary = make_reader(stream).get_summary()
        except (McapError, EOFError, ValueError, struct.error):
            return None
    return None if summary is None or summary.statistics is None else summary.statistics.message_count
