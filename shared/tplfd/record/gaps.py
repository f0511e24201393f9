"""Noticing what a recorder could not record, so that a log says where it has holes.

Three signs, each a :class:`Gap` (start and end in nanoseconds since the Unix epoch, a cause):

* the recorder's own clock jumped: its periodic tick ran late by more than the threshold (the
  process was stopped with SIGSTOP, paused, or starved of CPU; its Zenoh session may have expired
  meanwhile, and what was published then is lost);
* its session to the router was lost, and is back (the gap runs from the last tick that still saw the
  session: what was published after it may not have arrived);
* a periodic stream (``robot/state``) was silent longer than the threshold: consecutive samples'
  publish times jump (the robot stopped publishing, or the samples did not reach the recorder).

A gap that overlaps one already reported is not reported again (a paused recorder sees both its
clock jump and the state stream jump); stream gaps wait for the next tick, so that the recorder's
own cause, seen at that tick, comes first.
"""

from __future__ import annotations

import datetime
from collections import deque
from dataclasses import dataclass

GAP_METADATA = "tplfd.gap"


@dataclass(frozen=True)
class Gap:
    """A stretch of time the recording may lack; times in ns since the Unix epoch."""

    start_ns: int
    end_ns: int
    cause: str
    key: str = ""

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    def metadata(self) -> dict[str, str]:
        """The MCAP metadata record's fields (strings, as MCAP stores them)."""
        return {"start_ns": str(self.start_ns), "end_ns": str(self.end_ns),
                "duration_s": f"{self.duration_s:.3f}", "key": self.key, "cause": self.cause}

    def reason(self) -> str:
        """A sentence for the recorder's error key."""
        def clock(ns: int) -> str:
            return datetime.datetime.fromtimestamp(ns * 1e-9, datetime.timezone.utc).strftime("%H:%M:%S.%f")[:-3]
        return (f"gap in the recording: {self.duration_s:.2f} s from {clock(self.start_ns)} to "
                f"{clock(self.end_ns)} UTC may be missing: {self.cause}")


class GapDetector:
    """Watches the recorder's ticks, its session and the periodic streams for gaps.

    threshold_s : a silence or delay longer than this is a gap (well above the tick period and the
        streams' periods)
    streams : keys whose samples come periodically (e.g. ``tplfd/cell1/robot/state``)
    """

    def __init__(self, threshold_s: float, streams: tuple[str, ...] = ()) -> None:
        self.threshold_ns = int(threshold_s * 1e9)
        self.streams = frozenset(streams)
        self._last_published: dict[str, int] = {}
        self._pending: list[Gap] = []
        self._reported: deque[Gap] = deque(maxlen=8)
        self._last_tick: int | None = None
        self._connected_at: int | None = None     # wall time of the last tick that saw the session
        self._lost_at: int | None = None

    def on_sample(self, key: str, publish_time_ns: int | None) -> None:
        """Note one recorded sample's publish time (a gap in a stream waits for the next tick)."""
        if key not in self.streams or publish_time_ns is None:
            return
        previous = self._last_published.get(key)
        self._last_published[key] = publish_time_ns
        if previous is not None and publish_time_ns - previous > self.threshold_ns:
            self._pending.append(Gap(previous, publish_time_ns, key=key, cause=(
                f"no {key} sample for {(publish_time_ns - previous) * 1e-9:.2f} s (its publisher "
                f"stopped, or its samples did not reach the recorder)")))

    def on_tick(self, now_ns: int, monotonic_ns: int, connected: bool, shed: list[Gap] | None = None) -> list[Gap]:
        """The gaps noticed at this tick, new ones only.

        now_ns : wall clock (ns since the epoch); monotonic_ns : a monotonic clock (ns);
        connected : whether the recorder's session reaches a router or peer now;
        shed : gaps of samples the recorder itself did not keep (its backlog full): always new, and
            first, so that the silence of a stream they make is not reported again
        """
        for gap in shed or ():
            self._reported.append(gap)
        gaps: list[Gap] = []
        if self._last_tick is not None and monotonic_ns - self._last_tick > self.threshold_ns:
            late = monotonic_ns - self._last_tick
            gaps.append(Gap(now_ns - late, now_ns, cause=(
                f"the recorder did not run for {late * 1e-9:.2f} s (stopped, paused or starved of "
                f"CPU): samples published meanwhile may be lost")))
        self._last_tick = monotonic_ns
        if connected:
            self._connected_at = now_ns
        if not connected and self._lost_at is None:
            self._lost_at = self._connected_at if self._connected_at is not None else now_ns
        elif connected and self._lost_at is not None:
            gaps.append(Gap(self._lost_at, now_ns, cause=(
                "the recorder's session to the router was lost: samples published meanwhile are not "
                "recorded")))
            self._lost_at = None
        gaps += self._pending
        self._pending = []
        return list(shed or ()) + [gap for gap in gaps if self._is_new(gap)]

    def _is_new(self, gap: Gap) -> bool:
        slack = self.threshold_ns
        if any(gap.start_ns < seen.end_ns + slack and gap.end_ns > seen.start_ns - slack
               for seen in self._reported):
            return False
        self._reported.append(gap)
        return True
