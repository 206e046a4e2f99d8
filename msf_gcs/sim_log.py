"""A flight as the simulator saw it: its JSONL log (``msf-gcs sim --log``, ``EmbeddedSim(log_path=...)``) read back.

Each state record carries the vehicle's true position and every moving obstacle's true position
(``dynamic_enu_m``) and surface distance (``dynamic_m``), beside the nearest static obstacle's distance; event records
(``armed``, ``disarmed``, ``mode``, ``collision``, ``failsafe``, ``limit_clamp``, ...) are interleaved. So a flight is
judged independently of the ground's own view (its ADS-B tracks and LOCAL_POSITION_NED).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["FlightTruth", "flight_truth", "path_between", "read_sim_log"]


def read_sim_log(path: str | Path) -> list[dict[str, Any]]:
    """Every record of a simulator log, in order."""
    with Path(path).open(encoding="utf-8") as lines:
        return [json.loads(line) for line in lines if line.strip()]


@dataclass(frozen=True, kw_only=True, eq=False)
class FlightTruth:
    """From the first ``armed`` event to the last ``disarmed`` one (vehicle seconds, ENU metres)."""

    duration_s: float
    flown_m: float  # everything from arming to disarming, take-off and landing included
    path_flown_m: float | None  # from leaving the start's vertical to reaching the goal's (``path_between``)
    final_enu_m: tuple[float, ...] | None
    min_dynamic_m: float | None  # closest approach to a moving obstacle's surface (centre of the vehicle)
    closest_mover: str | None
    min_static_m: float | None
    events: dict[str, int]  # how many of each event kind (collision, failsafe, limit_clamp, mode, ...)
    track_enu_m: npt.NDArray[np.float64] = field(repr=False)
    movers_enu_m: dict[str, npt.NDArray[np.float64]] = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "duration_s": round(self.duration_s, 2),
            "flown_m": round(self.flown_m, 3),
            "path_flown_m": None if self.path_flown_m is None else round(self.path_flown_m, 3),
            "final_enu_m": None if self.final_enu_m is None else [round(v, 3) for v in self.final_enu_m],
            "min_dynamic_m": None if self.min_dynamic_m is None else round(self.min_dynamic_m, 3),
            "closest_mover": self.closest_mover,
            "min_static_m": None if self.min_static_m is None else round(self.min_static_m, 3),
            "events": dict(self.events),
        }


def _window(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    armed = [i for i, r in enumerate(records) if r.get("event") == "armed"]
    if not armed:
        return []
    disarmed = [i for i, r in enumerate(records) if r.get("event") == "disarmed" and i > armed[0]]
    return records[armed[0] : (disarmed[-1] + 1) if disarmed else len(records)]


def _length(track: npt.NDArray[np.float64]) -> float:
    return float(np.sum(np.linalg.norm(np.diff(track, axis=0), axis=1))) if len(track) > 1 else 0.0


def path_between(
    track_enu_m: npt.NDArray[np.float64], start_enu_m: Any, goal_enu_m: Any, column_m: float = 0.2
) -> npt.NDArray[np.float64] | None:
    """The part of a flown track that is the path: from the last sample within ``column_m`` (horizontally) of the
    start before it first leaves that column, to the first sample within ``column_m`` of the goal; so the take-off
    climb and the landing descent are not counted. None when the track never reaches the goal's column."""
    horizontal = track_enu_m[:, :2]
    near_goal = np.flatnonzero(np.linalg.norm(horizontal - np.asarray(goal_enu_m)[:2], axis=1) <= column_m)
    away = np.flatnonzero(np.linalg.norm(horizontal - np.asarray(start_enu_m)[:2], axis=1) > column_m)
    if len(near_goal) == 0 or len(away) == 0 or away[0] > near_goal[0]:
        return None
    return track_enu_m[max(int(away[0]) - 1, 0) : int(near_goal[0]) + 1]


def flight_truth(records: list[dict[str, Any]], start_enu_m: Any = None, goal_enu_m: Any = None) -> FlightTruth:
    """The flight in ``records`` (see :class:`FlightTruth`); an empty one when the vehicle never armed.
    ``path_flown_m`` needs the plan's ``start_enu_m`` and ``goal_enu_m``."""
    window = _window(records)
    states = [r for r in window if "pos_enu_m" in r]
    events: dict[str, int] = {}
    for r in window:
        if "event" in r:
            events[r["event"]] = events.get(r["event"], 0) + 1
    track = np.array([r["pos_enu_m"] for r in states], dtype=np.float64).reshape(-1, 3)
    movers: dict[str, list[list[float]]] = {}
    for r in states:
        for name, pos in r.get("dynamic_enu_m", {}).items():
            movers.setdefault(name, []).append(pos)
    best, closest = math.inf, None
    for r in states:
        for name, gap in r.get("dynamic_m", {}).items():
            if gap < best:
                best, closest = gap, name
    statics = [r["nearest_static_m"] for r in states if r.get("nearest_static_m") is not None]
    times = [r["t"] for r in window if "t" in r]
    path = None if start_enu_m is None or goal_enu_m is None else path_between(track, start_enu_m, goal_enu_m)
    return FlightTruth(
        duration_s=(times[-1] - times[0]) if times else 0.0,
        flown_m=_length(track),
        path_flown_m=None if path is None else _length(path),
        final_enu_m=tuple(float(v) for v in track[-1]) if len(track) else None,
        min_dynamic_m=best if closest is not None else None,
        closest_mover=closest,
        min_static_m=min(statics) if statics else None,
        events=events,
        track_enu_m=track,
        movers_enu_m={k: np.asarray(v, dtype=np.float64) for k, v in movers.items()},
    )
