"""The default transport: Eclipse Cyclone DDS's Python binding with ROS 2's wire conventions.

A ROS 2 topic ``/name`` is the DDS topic ``rt/name``; types are named as in
:mod:`vehicle_io.messages`; QoS is ROS 2's default (``rmw_qos_profile_default``: reliable,
volatile, keep last 10), so it talks to nodes on ``rmw_cyclonedds_cpp``. The domain is
``ROS_DOMAIN_ID`` (0 when unset), as in ROS 2; ``CYCLONEDDS_URI`` is read by Cyclone itself.

:meth:`publisher_types` reads Cyclone's built-in ``DCPSPublication`` topic (every writer discovery
knows, with its topic and type name), so the node can name a publisher whose type differs from its
reader's: DDS never matches the two, and says nothing.

Everything runs on the calling thread: :meth:`spin` waits on one WaitSet for data or the next
timer tick, so callbacks never run concurrently (as in rclpy's single-threaded executor). Ticks
are scheduled on the monotonic clock; ``now_ns`` (stamps, the node's clock) is the wall clock.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from typing import Any

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
from cyclonedds.core import DDSException, InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from chicken_traffic.errors import ChickenInputError
from vehicle_io.messages import ros_name_of_dds_type

log = logging.getLogger("vehicle_io")

ROS_DEFAULT_QOS = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(10),
)
"""ROS 2's default QoS profile for topics."""

TAKE_BATCH = 64


def ros_domain_id(value: str | int | None = None) -> int:
    """The DDS domain: ``value``, else ``ROS_DOMAIN_ID``, else 0; ChickenInputError outside 0..232."""
    raw = os.environ.get("ROS_DOMAIN_ID", "0") if value is None else value
    try:
        domain = int(raw)
    except (TypeError, ValueError):
        raise ChickenInputError(f"ROS domain id must be an integer 0..232, got {raw!r}") from None
    if not 0 <= domain <= 232:
        raise ChickenInputError(f"ROS domain id must be in 0..232, got {domain}")
    return domain


def loopback_config() -> str:
    """A ``CYCLONEDDS_URI`` value that keeps all traffic on 127.0.0.1 (unicast discovery on ``lo``)."""
    return (
        "<CycloneDDS><Domain id='any'><General><Interfaces><NetworkInterface name='lo'/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>30</MaxAutoParticipantIndex><Peers><Peer address='127.0.0.1'/></Peers>"
        "</Discovery></Domain></CycloneDDS>"
    )


class CycloneTransport:
    """Publishers, subscriptions and one periodic timer on a Cyclone DDS participant."""

    name = "cyclonedds"

    def __init__(self, domain_id: int | None = None) -> None:
        self.domain_id = ros_domain_id(domain_id)
        try:
            self.participant = DomainParticipant(self.domain_id)
        except DDSException as exc:
            uri = os.environ.get("CYCLONEDDS_URI", "(unset)")
            raise ChickenInputError(f"Cyclone DDS could not start on domain {self.domain_id} ({exc}); check CYCLONEDDS_URI = {uri[:200]}") from None
        self._waitset = WaitSet(self.participant)
        self._readers: list[tuple[DataReader, Callable[[Any], None]]] = []
        self._writers: list[DataWriter] = []
        self._conditions: list[ReadCondition] = []
        self._topics: dict[str, Topic] = {}
        self._publications = BuiltinDataReader(self.participant, BuiltinTopicDcpsPublication)
        self._writers_known: dict[Any, tuple[str, str]] = {}
        """Every other participant's alive writer discovery reported: key -> (DDS topic, DDS type)."""
        self._stopped = False

    def _topic(self, name: str, message_type: type) -> Topic:
        if name not in self._topics:
            self._topics[name] = Topic(self.participant, "rt" + name, message_type, qos=ROS_DEFAULT_QOS)
        return self._topics[name]

    def publisher(self, topic: str, message_type: type) -> Callable[[Any], None]:
        """A function that publishes one message of ``message_type`` on ``topic`` (a ROS 2 name)."""
        writer = DataWriter(self.participant, self._topic(topic, message_type), qos=ROS_DEFAULT_QOS)
        self._writers.append(writer)
        return writer.write

    def subscribe(self, topic: str, message_type: type, callback: Callable[[Any], None]) -> None:
        """Call ``callback(message)`` from :meth:`spin` for every message on ``topic``."""
        reader = DataReader(self.participant, self._topic(topic, message_type), qos=ROS_DEFAULT_QOS)
        condition = ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        self._waitset.attach(condition)
        self._conditions.append(condition)
        self._readers.append((reader, callback))

    def publisher_types(self, topic: str) -> list[str]:
        """The ROS 2 type names of the other participants' writers on ``topic`` that discovery knows alive now.

        Discovery's news since the last call is taken (a writer alive, or gone: its key disposed) into a table, so a
        call costs a dictionary scan, not a decoding of every writer of the domain.
        """
        own = self.participant.guid
        while True:
            news = self._publications.take(N=TAKE_BATCH)
            for writer in news:
                if isinstance(writer, InvalidSample):  # no key to go by
                    continue
                if writer.sample_info.instance_state == InstanceState.Alive and writer.participant_key != own:
                    self._writers_known[writer.key] = (writer.topic_name, writer.type_name)
                else:
                    self._writers_known.pop(writer.key, None)
            if len(news) < TAKE_BATCH:
                break
        return [ros_name_of_dds_type(kind) for name, kind in self._writers_known.values() if name == "rt" + topic]

    @staticmethod
    def now_ns() -> int:
        """Wall-clock time in nanoseconds, as ROS 2's system clock."""
        return time.time_ns()

    def _dispatch(self) -> None:
        for reader, callback in self._readers:
            while True:
                try:
                    samples = reader.take(N=TAKE_BATCH)
                except Exception as exc:  # noqa: BLE001 -- undecodable bytes from a peer must not stop the node
                    log.warning("dropped undecodable data on %s: %s", reader.topic.name, exc)
                    break
                for sample in samples:
                    if not isinstance(sample, InvalidSample):  # a writer left: no data
                        callback(sample)
                if len(samples) < TAKE_BATCH:
                    break

    def spin(self, period_s: float, on_tick: Callable[[int], None], duration_s: float | None = None) -> None:
        """Deliver messages and call ``on_tick(now_ns)`` every ``period_s`` for ``duration_s`` (None: until :meth:`stop`).

        Ticks are scheduled on a fixed grid of the monotonic clock from the start (no drift, and
        a step of the wall clock neither stops nor rushes them); a tick more than one period late
        is skipped rather than run twice. ``now_ns`` handed to ``on_tick`` is the wall clock.
        """
        period_ns = int(period_s * 1e9)
        start = time.monotonic_ns()
        next_tick = start + period_ns
        until = None if duration_s is None else start + int(duration_s * 1e9)
        self._stopped = False
        while not self._stopped:
            deadline = next_tick if until is None else min(next_tick, until)
            remaining = deadline - time.monotonic_ns()
            if remaining > 0:
                # Not wait_until: in cyclonedds 11.0.1 it hands Cyclone a one-pointer buffer for the list of
                # triggered conditions, which overflows (a segfault) when several readers have data at once.
                self._waitset.wait(remaining)
            self._dispatch()
            now = time.monotonic_ns()
            if now >= next_tick:
                on_tick(self.now_ns())
                next_tick += period_ns
                if next_tick <= now:
                    next_tick = now + period_ns - (now - next_tick) % period_ns
            if until is not None and now >= until:
                break

    def stop(self) -> None:
        """Make :meth:`spin` return after its current wait (safe from a signal handler)."""
        self._stopped = True

    def close(self) -> None:
        """Delete every entity, children first, while the interpreter is fully alive.

        Left to the garbage collector at interpreter exit, cyclonedds' deletions sometimes hang
        (seen here with a peer that left earlier), so a node would never exit by itself.
        """
        for condition in self._conditions:
            self._waitset.detach(condition)
        entities = [*self._conditions, *(reader for reader, _ in self._readers), *self._writers, self._publications,
                    self._waitset, *self._topics.values(), self.participant]
        for entity in entities:
            entity.__del__()  # dds_delete now; the later __del__ of the Python object is then a no-op
        self._conditions, self._readers, self._writers, self._topics = [], [], [], {}
