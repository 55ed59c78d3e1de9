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
import os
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
    """What :func:`read_recording` (or :func:`mcap_records`) found besides the messages."""

    config: dict[str, Any] | None = None
    complete: bool = False
    """The end marker was found (it may precede the last chunk: check ``truncated`` too)."""
    truncated: bool = False
    """The file ends (or stops being readable) before its data section's end: the rest is lost."""
    size_bytes: int = 0
    read_bytes: int = 0
    """Where the last whole record read ends (all of the data section in a whole file)."""
    damaged_chunks: int = 0
    """Chunks whose data did not decompress or check out, skipped; the records after them are read."""
    damaged_bytes: int = 0

    @property
    def lost(self) -> str | None:
        """What could not be read, in a sentence (None: nothing)."""
        parts = []
        unread = self.size_bytes - self.read_bytes
        if self.truncated and unread:
            parts.append(f"cut short or unreadable after byte {self.read_bytes:,}: the last {unread:,} of {self.size_bytes:,} bytes "
                         f"({unread / max(self.size_bytes, 1):.0%}) lost")
        elif self.truncated:
            parts.append(f"cut short after its last whole record (byte {self.read_bytes:,}): what the recorder had not yet written is lost")
        if self.damaged_chunks:
            parts.append(f"{self.damaged_chunks} damaged chunk(s) of {self.damaged_bytes:,} bytes skipped")
        return "; ".join(parts) or None


def mcap_records(path: str | Path, found: Recording) -> Iterator[Any]:
    """Every readable record of the MCAP file at ``path`` up to its data section's end, chunks opened; fills ``found``.

    A file cut short (a recorder killed with SIGKILL, a copy interrupted) yields every whole record before the
    cut and sets ``found.truncated``; a chunk whose bytes are damaged (it does not decompress, or fails its CRC)
    is skipped and counted, and reading goes on after it. Never raises for what the file holds.
    """
    from mcap.exceptions import McapError
    from mcap.records import Chunk, DataEnd
    from mcap.stream_reader import StreamReader, breakup_chunk
    from zstandard import ZstdError

    unreadable = (McapError, EOFError, ValueError, struct.error, ZstdError, RuntimeError)  # RuntimeError: lz4's
    found.size_bytes = os.path.getsize(path)
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, emit_chunks=True).records:
                found.read_bytes = stream.tell()
                if isinstance(record, Chunk):
                    try:
                        yield from breakup_chunk(record, validate_crc=True)
                    except unreadable:
                        found.damaged_chunks += 1
                        found.damaged_bytes += len(record.data)
                    continue
                yield record
                if isinstance(record, DataEnd):
                    return
        except unreadable:
            found.truncated = True


def read_recording(path: str | Path, found: Recording) -> Iterator[RecordedMessage]:
    """The messages of an MCAP file in the order they were written; fills ``found`` on the way.

    What a damaged or cut file still holds is yielded (see :func:`mcap_records`).
    """
    from mcap.records import Channel, Message, Metadata, Schema

    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    for record in mcap_records(path, found):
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


def message_count(path: str | Path) -> int | None:
    """The number of messages from the file's summary; None when it has none (a file cut short, or not MCAP)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        try:
            summary = make_reader(stream).get_summary()
        except (McapError, EOFError, ValueError, struct.error, OSError):  # OSError: a file shorter than a footer
            return None
    return None if summary is None or summary.statistics is None else summary.statistics.message_count
