"""Pedestrian tracks from successive detections: position and a smoothed velocity per track id."""

from __future__ import annotations

import math
from dataclasses import dataclass

ANONYMOUS = "anonymous-"
"""Prefix of the ids given to detections that arrive without a tracker id."""


@dataclass
class Track:
    """The latest position of one pedestrian (map frame, m) and its velocity (m/s; None until seen twice)."""

    position: tuple[float, float]
    velocity: tuple[float, float] | None
    stamp_ns: int
    """When the latest position was measured (the detection's stamp, or its arrival if unstamped)."""
    seen_ns: int
    """When the latest detection was measured or arrived, whichever is earlier (the node's clock): what the timeouts
    are measured against."""


class PedestrianTracker:
    """Velocity per track id from successive positions, exponentially smoothed (or as given).

    Detections without an id continue the nearest anonymous track within ``gate`` metres, else
    start a new one.

    Invariant: every detection taken refreshes its track (``seen_ns``): the pedestrian is there.
    One stamped no later than its track's last (out of order, or after one stamped ahead of the
    clock) changes nothing else: it carries no newer position or motion. So one bad stamp cannot
    make a pedestrian who keeps being detected look gone.
    """

    def __init__(self, smoothing: float, gate: float, forget_after_ns: int) -> None:
        self.smoothing = smoothing
        self.gate = gate
        self.forget_after_ns = forget_after_ns
        self.tracks: dict[str, Track] = {}
        self._anonymous_count = 0

    def update(self, observations: list[tuple[str, float, float]], stamp_ns: int, seen_ns: int,
               velocities: list[tuple[float, float] | None] | None = None) -> None:
        """Add one message's detections: ``(track_id or "", x, y)`` each, measured at ``stamp_ns``.

        ``velocities`` (one per observation, from a message that carries them) are taken as
        they are instead of being estimated; a None among them is estimated.
        """
        claimed: set[str] = set()
        for index, (track_id, x, y) in enumerate(observations):
            key = track_id or self._anonymous_match(x, y, claimed)
            claimed.add(key)
            if velocities is None or velocities[index] is None:
                self._observe(key, (x, y), stamp_ns, seen_ns)
            else:
                self.tracks[key] = Track((x, y), velocities[index], stamp_ns, seen_ns)
        self.forget(seen_ns)

    def fresh(self, now_ns: int, timeout_ns: int) -> dict[str, Track]:
        """Tracks seen at most ``timeout_ns`` before ``now_ns`` (none seen after it: the clock stepped back)."""
        return {key: track for key, track in self.tracks.items() if 0 <= now_ns - track.seen_ns <= timeout_ns}

    def _observe(self, key: str, position: tuple[float, float], stamp_ns: int, seen_ns: int) -> None:
        track = self.tracks.get(key)
        if track is None:
            self.tracks[key] = Track(position, None, stamp_ns, seen_ns)
            return
        dt = (stamp_ns - track.stamp_ns) * 1e-9
        if dt <= 0:  # an older measurement: no motion to take, but the pedestrian is still there
            track.seen_ns = max(track.seen_ns, seen_ns)
            return
        measured = ((position[0] - track.position[0]) / dt, (position[1] - track.position[1]) / dt)
        if track.velocity is None:
            velocity = measured
        else:
            a = self.smoothing
            velocity = (a * measured[0] + (1 - a) * track.velocity[0], a * measured[1] + (1 - a) * track.velocity[1])
        self.tracks[key] = Track(position, velocity, stamp_ns, seen_ns)

    def _anonymous_match(self, x: float, y: float, claimed: set[str]) -> str:
        candidates = [
            (math.hypot(x - t.position[0], y - t.position[1]), key)
            for key, t in self.tracks.items()
            if key.startswith(ANONYMOUS) and key not in claimed
        ]
        if candidates:  # none: a new track even under an infinite gate (inf <= inf would continue a track "")
            distance, key = min(candidates)
            if distance <= self.gate:
                return key
        self._anonymous_count += 1
        return f"{ANONYMOUS}{self._anonymous_count}"

    def forget(self, now_ns: int) -> None:
        """Drop tracks unseen for ``forget_after_ns``: the table stays small over long runs. Called only when
        perception reports (a track is never forgotten because perception fell silent)."""
        self.tracks = {key: t for key, t in self.tracks.items() if now_ns - t.seen_ns <= self.forget_after_ns}
