"""``msf-gcs avoid-bench`` on the fixed 100-episode CI subset (``tests/fixtures/avoid-suite-100``: ``msf-gcs
scenarios generate --seed 2027 --count 100``, every tier in the suite's proportions), and its folder handling.

The assertions are the issue's targets that the avoider meets on this subset today (the rest, and the figures,
are reported by the benchmark itself: ``summary.md``; the dense and fast erratic tiers do not meet theirs yet)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from msf_gcs.avoidbench import BenchFolderError, Truth, run_bench, total_steering_deg
from msf_gcs.cli import main as msf_gcs
from msf_gcs.suite import load_manifest
from planners import load_scenario

SUITE = Path(__file__).resolve().parents[1] / "fixtures" / "avoid-suite-100"


@pytest.fixture(scope="module")
def subset(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("bench")
    summary = run_bench(SUITE, out, {"avoiders": ["apf"]}, workers=2)
    return out, summary


@pytest.mark.timeout(600)
def test_ci_subset_flies_every_episode(subset: tuple[Path, dict[str, Any]]) -> None:
    out, summary = subset
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(rows) == 100 and {r["tier"] for r in rows} == {f"T{k}" for k in range(7)}
    assert (out / "summary.md").read_text().startswith("# Avoidance benchmark")
    everything = summary["all"]["apf"]
    assert everything["episodes"] == 100
    # never clipped by the vehicle, never out of the geofence, never an offboard-loss failsafe
    assert everything["limit_clamps"] == 0 and everything["geofence_breaches"] == 0
    assert everything["failsafes"] == 0


def test_ci_subset_no_collision_where_movers_are_not_fast(subset: tuple[Path, dict[str, Any]]) -> None:
    _, summary = subset
    for tier in ("T0", "T1", "T2", "T6"):
        stats = summary["by_tier"][tier]["apf"]
        assert stats["collisions_certified"] == 0, (tier, stats)
        assert stats["success"] >= stats["certified"], (tier, stats)  # every certified episode at the goal


def test_ci_subset_blocking_tier_recovers_by_replanning(subset: tuple[Path, dict[str, Any]]) -> None:
    _, summary = subset
    stats = summary["by_tier"]["T6"]["apf"]
    assert stats["episodes_replanned"] == stats["episodes"] == stats["recovered_after_replan"], stats
    assert stats["episodes_detected"] == stats["episodes"], stats
    # from the truth: a mover stood on the path ahead in most episodes (the rest: slow crossers), detected in time
    assert stats["detections_within_3s"] == stats["episodes_blocked"] > stats["episodes"] // 2, stats
    assert stats["detections_within_3s_of_follow_start"] == stats["episodes"], stats


def test_ci_subset_static_clearance_of_every_tier(subset: tuple[Path, dict[str, Any]]) -> None:
    _, summary = subset
    for tier, by_avoider in summary["by_tier"].items():  # r_safe 0.5; the target r_safe - 0.05: see summary.md
        least = by_avoider["apf"]["min_static_m"]
        assert least is None or least >= 0.5 - 0.1, (tier, least)  # None: a tier without static obstacles


def test_ci_subset_dense_and_fast_erratic_tiers_collide_rarely(subset: tuple[Path, dict[str, Any]]) -> None:
    """Not the targets yet (0 on the dense tier, 2 % on the fast erratic ones): at most 2 collisions on the
    certified episodes of each (8 in all before the shield's escape set, 4 with it)."""
    _, summary = subset
    for tier in ("T3", "T4", "T5"):
        stats = summary["by_tier"][tier]["apf"]
        assert stats["collisions_certified"] <= 2, (tier, stats)


def test_bite_pure_pursuit_collides(tmp_path: Path) -> None:
    """The suite bites: the generator's own check (the nominal trajectory, no avoidance, meets a mover) on every
    episode, and pure pursuit flown on the first seven (one of each tier; the full figure, 39 of 40 on the first
    40 with ORCA and the position-only APF beside it, is in benchmarks/results/avoid-bench-100)."""
    entries = load_manifest(SUITE / "manifest.json")["episodes"]
    assert sum(e["nominal_collides"] for e in entries) >= 0.95 * len(entries)
    summary = run_bench(SUITE, tmp_path, {"avoiders": ["none"], "episodes": list(range(7))}, workers=2)
    stats = summary["all"]["none"]
    assert stats["episodes"] == 7 and stats["collisions"] == 7


def test_resume_and_refusal(subset: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    out, summary = subset
    again = run_bench(SUITE, out, {"avoiders": ["apf"]}, workers=1)  # everything is done: nothing flies
    assert again["all"] == summary["all"]
    with pytest.raises(BenchFolderError, match="--out"):
        run_bench(SUITE, out, {"avoiders": ["none"]}, workers=1)
    (tmp_path / "stray.txt").write_text("x")
    assert msf_gcs(["avoid-bench", "--scenarios", str(SUITE), "--out", str(tmp_path), "--avoiders", "apf"]) == 2
    assert msf_gcs(["avoid-bench", "--scenarios", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert msf_gcs(["avoid-bench", "--scenarios", str(SUITE), "--out", str(tmp_path / "o"), "--avoiders", "x"]) == 2


def test_total_steering_of_a_square_corner() -> None:
    import numpy as np

    track = np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [5.0, 5.0, 0.0]])
    assert total_steering_deg(track) == pytest.approx(90.0, abs=1.0)


def test_blocking_onset_is_when_a_mover_stands_on_the_path_ahead() -> None:
    """The blocking tier's detection figure starts when a mover hovers on the path ahead (from the truth): not
    while it flies along the path, not where the vehicle has already passed."""
    scenario = load_scenario(
        {
            "format": "msf-scenario/1",
            "bounds": {"min": [0, 0, 0], "max": [40, 20, 10]},
            "resolution_m": 1.0,
            "start": [2, 10, 3],
            "goal": [38, 10, 3],
            "home": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0},
            "vehicle": {"radius_m": 0.3, "safety_margin_m": 0.2},
            "obstacles": [],
            "dynamic_obstacles": [
                {  # flies 8 m along the path at 2 m/s towards the vehicle (4 s), hovers 10 s, leaves sideways
                    "id": "b",
                    "radius_m": 1.0,
                    "motion": {
                        "type": "waypoints",
                        "points": [[30, 10, 3], [22, 10, 3], [22, 18, 3]],
                        "speed_mps": 2.0,
                        "dwell_s": [0.0, 10.0, 0.0],
                        "loop": False,
                    },
                }
            ],
        }
    )
    path = np.array([[2.0, 10.0, 3.0], [38.0, 10.0, 3.0]])
    for vehicle_x in (2.0, 25.0):  # before the blocker's hover point, then past it
        truth = Truth(scenario, 30.0)
        for k in range(0, 2001):
            truth.t.append(k / 100.0)
            truth.pos.append(np.array([vehicle_x, 10.0, 3.0]))
        onset = truth.blocking_onset_s(path, 1.0, 20.0)
        if vehicle_x < 22.0:
            assert onset is not None and abs(onset - 4.0) <= 0.02, onset
        else:
            assert onset is None, onset
    assert Truth(scenario, 30.0).blocking_onset_s(path, 1.0, 20.0) is None  # nothing flown
