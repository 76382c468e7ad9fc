"""What the viewer remembers and which instant it shows: bounded per-agent tracks and a playback clock.

A ``Track`` keeps the last ``capacity`` skeleton frames of one agent in preallocated arrays (no
unbounded queue: old frames fall off the back). ``Playback`` maps wall time to the sim instant
on screen: live (the newest frame), playing at a speed, or paused at a scrubbed instant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from footfall.viz.geometry import POINTS

N_JOINTS = 7
N_TOES = 2           # footfall.core.body.TOE_JOINT_NAMES: l/r_metatarsophalangeal
PHASES: tuple[str, ...] = ("stand", "T1", "T2", "T3")
SUPPORTS: tuple[str, ...] = ("left", "right", "double")
Mode = Literal["live", "playing", "paused"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Pose:
    """One skeleton frame of one agent.

    positions_m: (11, 3) float64 world points in ``POINTS`` order; angles_rad: (7,) joint angles
    in skeleton order (sacroiliac, l_hip, l_knee, l_ankle, r_hip, r_knee, r_ankle);
    toe_angles_rad: (2,) the toe joints left, right (toes' pitch - foot pitch, + bent up),
    zeros (straight toes) for sources written before the toe joint.
    """

    stamp_ns: int
    positions_m: np.ndarray
    angles_rad: np.ndarray
    step_index: int = 0
    phase: str = "T1"
    support: str = "double"
    toe_angles_rad: np.ndarray = field(default_factory=lambda: np.zeros(N_TOES))


class Track:
    """Bounded history of one agent's frames, ordered by ``stamp_ns``.

    Storage is 2 x capacity rows; when the end is reached the newest ``capacity`` rows move to
    the front, so appends are amortised O(1) and the live window is one contiguous slice that
    ``np.searchsorted`` can bisect.
    """

    def __init__(self, capacity: int = 3600) -> None:
        if capacity < 2:
            raise ValueError(f"track capacity must be >= 2, got {capacity}")
        self.capacity = int(capacity)
        rows = 2 * self.capacity
        self._stamps = np.zeros(rows, dtype=np.int64)
        self._positions = np.zeros((rows, len(POINTS), 3))
        self._angles = np.zeros((rows, N_JOINTS))
        self._toes = np.zeros((rows, N_TOES))
        self._step = np.zeros(rows, dtype=np.int64)
        self._phase = np.zeros(rows, dtype=np.int8)
        self._support = np.zeros(rows, dtype=np.int8)
        self._start = 0
        self._end = 0
        self.dropped_out_of_order = 0
        self.origin_ns = 0      # first stamp of the current walk (kept when old frames roll off)

    def __len__(self) -> int:
        return self._end - self._start

    def clear(self) -> None:
        self._start = self._end = 0

    def append(self, pose: Pose) -> None:
        """Add the newest frame. A stamp older than the newest (a new walk or a replay
        restarting) starts the track afresh rather than interleaving two timelines."""
        if len(self) and pose.stamp_ns <= self._stamps[self._end - 1]:
            if pose.stamp_ns == self._stamps[self._end - 1]:
                self.dropped_out_of_order += 1
                return
            self.clear()
        if self._end == len(self._stamps):
            keep = self.capacity - 1
            src = slice(self._end - keep, self._end)
            for arr in (self._stamps, self._positions, self._angles, self._toes, self._step,
                        self._phase, self._support):
                arr[:keep] = arr[src]
            self._start, self._end = 0, keep
        if not len(self):
            self.origin_ns = int(pose.stamp_ns)
        i = self._end
        self._stamps[i] = pose.stamp_ns
        self._positions[i] = pose.positions_m
        self._angles[i] = pose.angles_rad
        self._toes[i] = pose.toe_angles_rad
        self._step[i] = pose.step_index
        self._phase[i] = PHASES.index(pose.phase) if pose.phase in PHASES else 0
        self._support[i] = SUPPORTS.index(pose.support) if pose.support in SUPPORTS else 2
        self._end += 1
        if len(self) > self.capacity:
            self._start = self._end - self.capacity

    @property
    def oldest_ns(self) -> int | None:
        return int(self._stamps[self._start]) if len(self) else None

    @property
    def newest_ns(self) -> int | None:
        return int(self._stamps[self._end - 1]) if len(self) else None

    def index_at(self, stamp_ns: int) -> int | None:
        """Index (0 = oldest kept) of the last frame at or before ``stamp_ns``; the oldest
        frame when ``stamp_ns`` is earlier; None when empty."""
        if not len(self):
            return None
        stamps = self._stamps[self._start:self._end]
        k = int(np.searchsorted(stamps, stamp_ns, side="right")) - 1
        return max(k, 0)

    def pose(self, index: int) -> Pose:
        j = self._start + index
        if not 0 <= index < len(self):
            raise IndexError(f"track index {index} outside 0..{len(self) - 1}")
        return Pose(stamp_ns=int(self._stamps[j]), positions_m=self._positions[j].copy(),
                    angles_rad=self._angles[j].copy(), step_index=int(self._step[j]),
                    phase=PHASES[self._phase[j]], support=SUPPORTS[self._support[j]],
                    toe_angles_rad=self._toes[j].copy())

    def stamp(self, index: int) -> int:
        return int(self._stamps[self._start + index])

    def angles_since(self, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """Frames with stamp >= ``stamp_ns``: (stamps (k,) int64 ns, angles (k, 7) rad), copies."""
        stamps, angles, _ = self.joints_since(stamp_ns)
        return stamps, angles

    def joints_since(self, stamp_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Frames with stamp >= ``stamp_ns``: (stamps (k,) int64 ns, angles (k, 7) rad,
        toe angles (k, 2) rad [left, right]), copies."""
        stamps = self._stamps[self._start:self._end]
        k = int(np.searchsorted(stamps, stamp_ns, side="left"))
        rows = slice(self._start + k, self._end)
        return stamps[k:].copy(), self._angles[rows].copy(), self._toes[rows].copy()


class Playback:
    """The sim instant on screen. Wall time drives it; sim stamps bound it."""

    SPEEDS: tuple[float, ...] = (0.1, 0.25, 0.5, 1.0, 2.0, 4.0)

    def __init__(self) -> None:
        self.mode: Mode = "live"
        self.view_ns: int = 0
        self.speed = 1.0
        self.loop = False     # offline viewing: playing past the end starts again at the oldest

    def advance(self, wall_dt_s: float, *, oldest_ns: int | None, newest_ns: int | None) -> int:
        """Move the clock by ``wall_dt_s`` of wall time and clamp it to what is buffered."""
        if newest_ns is None or oldest_ns is None:
            return self.view_ns
        if self.mode == "live":
            self.view_ns = newest_ns
        elif self.mode == "playing":
            self.view_ns += int(max(wall_dt_s, 0.0) * self.speed * 1e9)
            if self.view_ns > newest_ns and self.loop:
                self.view_ns = oldest_ns
            elif self.view_ns >= newest_ns and not self.loop:
                # Caught up with the stream: follow it again.
                self.view_ns, self.mode = newest_ns, "live"
        self.view_ns = int(min(max(self.view_ns, oldest_ns), newest_ns))
        return self.view_ns

    def play(self) -> None:
        if self.mode == "paused":
            self.mode = "playing"

    def pause(self) -> None:
        self.mode = "paused"

    def go_live(self) -> None:
        self.mode = "live"

    def scrub(self, stamp_ns: int) -> None:
        self.mode = "paused"
        self.view_ns = int(stamp_ns)

    def set_speed(self, speed: float) -> None:
        if not (speed > 0 and np.isfinite(speed)):
            raise ValueError(f"playback speed must be > 0, got {speed!r}")
        self.speed = float(speed)

    def step(self, track: Track, frames: int) -> None:
        """Pause and move ``frames`` frames (negative = back) along ``track``'s stamps."""
        self.mode = "paused"
        i = track.index_at(self.view_ns)
        if i is None:
            return
        j = int(np.clip(i + frames, 0, len(track) - 1))
        self.view_ns = track.stamp(j)
