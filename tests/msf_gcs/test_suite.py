"""The avoidance benchmark suite: tiers, determinism, intercept placement, the bite check, certification, and
``msf-gcs scenarios generate`` / ``plot`` (resume, refusal, one-line errors)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from msf_gcs.cli import main
from msf_gcs.suite import (
    DEPART_S,
    SuiteFolder,
    generate_episode,
    load_manifest,
    read_maps,
    tier_counts,
    tier_of,
)
from msf_gcs.suite.worlds import column_clearance
from planners import load_scenario
from planners.dynamic import positions_enu_m
from sim.scenario import read_scenario

REPO = Path(__file__).resolve().parents[2]
MAPS = read_maps(REPO / "scenarios")
SUBSET = list(range(14))  # two of every tier


@pytest.fixture(scope="module")
def episodes() -> list[Any]:
    return [generate_episode(11, i, MAPS) for i in SUBSET]


def test_tier_proportions() -> None:
    assert tier_counts(1000) == {"T0": 150, "T1": 150, "T2": 100, "T3": 200, "T4": 150, "T5": 150, "T6": 100}
    assert set(tier_counts(7).values()) == {1}  # every tier in the first seven
    assert tier_counts(100) == {"T0": 15, "T1": 15, "T2": 10, "T3": 20, "T4": 15, "T5": 15, "T6": 10}
    assert [tier_of(i).key for i in SUBSET] == [tier_of(i + 20).key for i in SUBSET]


def test_episodes_are_pure_functions_of_seed_and_index(episodes: list[Any]) -> None:
    for index in (1, 6):  # T0 and T6: the cheap ones
        again = generate_episode(11, index, MAPS)
        assert again.scenario == episodes[index].scenario and again.entry == episodes[index].entry
    assert generate_episode(12, 1, MAPS).scenario != episodes[1].scenario


def test_every_tier_has_its_worlds_movers_and_sensing(episodes: list[Any]) -> None:
    expected_worlds = {"T0": {"paper-map1"}, "T1": {"open"}, "T2": {"open"}, "T4": {"open"}, "T6": {"doors"},
                       "T3": {"paper-map4", "paper-map5", "paper-map6"},
                       "T5": {"corridor", "paper-map4", "paper-map5", "paper-map6"}}  # fmt: skip
    counts = {"T0": (2, 2), "T1": (4, 8), "T2": (2, 4), "T3": (10, 20), "T4": (6, 12), "T5": (6, 12), "T6": (1, 5)}
    ids: set[str] = set()
    for ep in episodes:
        entry, doc = ep.entry, ep.scenario
        key = entry["tier"]
        assert entry["world"] in expected_worlds[key]
        low, high = counts[key]
        assert low - 1 <= entry["movers"] <= high, entry  # a mover that cannot be placed clear is left out
        assert ("traffic" in doc) == (key in ("T4", "T5"))
        kinds = {m["motion"]["type"] for m in doc["dynamic_obstacles"]}
        assert kinds <= {"T0": {"circle"}, "T1": {"line"}, "T2": {"line"}, "T3": {"circle", "line", "erratic"},
                         "T4": {"erratic"}, "T5": {"erratic"}, "T6": {"waypoints", "line"}}[key]  # fmt: skip
        for mover in doc["dynamic_obstacles"]:
            assert len(mover["id"]) <= 8 and mover["id"] not in ids
            ids.add(mover["id"])
        assert entry["traffic_registry"] == {m["id"]: m["radius_m"] for m in doc["dynamic_obstacles"]}
        load_scenario(doc)
        read_scenario(doc)


def test_movers_intercept_the_nominal_trajectory_and_the_suite_bites(episodes: list[Any]) -> None:
    misses = []
    for ep in episodes:
        scenario, nominal = load_scenario(ep.scenario), ep.nominal
        times = np.arange(DEPART_S, DEPART_S + nominal.duration_s, 0.02)
        own = nominal.position(times)
        centres = positions_enu_m([d.motion for d in scenario.dynamic_obstacles], times)
        radii = np.array([d.radius_m for d in scenario.dynamic_obstacles])
        misses.extend((np.linalg.norm(centres - own[:, None, :], axis=2) - radii).min(axis=0))
        start = np.asarray(scenario.start_enu_m)
        at_depart = positions_enu_m([d.motion for d in scenario.dynamic_obstacles], [DEPART_S])[0]
        assert np.all(np.linalg.norm(at_depart - start, axis=1) - radii >= 3.0)  # the start is clear
    assert max(misses) < 1.5  # every mover passes close to the vehicle's nominal position
    assert np.mean(np.array(misses) < 0.3) > 0.6  # most of them would hit a vehicle that does not avoid
    collides = [ep.entry["nominal_collides"] for ep in episodes]
    assert sum(collides) >= 13, collides  # weaker than the note's 95 %: a small subset (200: see the report)


def test_certificates_are_recorded(episodes: list[Any]) -> None:
    for ep in episodes:
        cert = ep.entry["certificate"]
        assert ep.entry["certified"] == (cert["status"] == "found")
        assert cert["time_limit_s"] == pytest.approx(3.0 * ep.entry["nominal_time_s"], abs=3e-3)
        if ep.entry["certified"]:
            assert 0.0 < cert["duration_s"] <= cert["time_limit_s"] + 0.25
            assert cert["min_clearance_m"] >= 0.5 - 1e-9  # r_safe of the vehicle
            # the certificate is flyable: its measured maxima within the vehicle's limits, which it records
            assert cert["limits"] == {"max_speed_mps": 5.0, "max_accel_mps2": 3.0, "max_course_rate_dps": 90.0,
                                      "max_pitch_deg": 45.0}  # fmt: skip
            for name, limit in cert["limits"].items():
                assert 0.0 <= cert["measured"][name] <= limit + 1e-6, (name, cert["measured"])
    assert sum(ep.entry["certified"] for ep in episodes) >= 13


def test_take_off_and_landing_columns_are_clear(episodes: list[Any]) -> None:
    """The vehicle climbs straight up to the start before departure (and lands straight down from the goal):
    both columns keep r_safe from the static obstacles, and no mover comes within 2 m of the take-off column
    before departure."""
    for ep in episodes:
        scenario = load_scenario(ep.scenario)
        r_safe = scenario.vehicle.r_safe_m
        assert column_clearance(scenario, scenario.start_enu_m) >= r_safe, ep.entry["file"]
        assert column_clearance(scenario, scenario.goal_enu_m) >= r_safe, ep.entry["file"]
        if not scenario.dynamic_obstacles:
            continue
        times = np.arange(0.0, DEPART_S + 1e-9, 0.05)
        centres = positions_enu_m([d.motion for d in scenario.dynamic_obstacles], times)
        radii = np.array([d.radius_m for d in scenario.dynamic_obstacles])
        start = np.asarray(scenario.start_enu_m)
        z = np.clip(centres[..., 2], scenario.bounds.min_enu_m[2], start[2])
        gap = np.hypot(centres[..., 0] - start[0], centres[..., 1] - start[1])
        assert float((np.hypot(gap, centres[..., 2] - z) - radii).min()) >= 2.0, ep.entry["file"]
    stuck = load_scenario(
        {"format": "msf-scenario/1", "bounds": {"min": [0, 0, 0], "max": [10, 10, 10]}, "start": [5, 5, 6],
         "goal": [8, 8, 2], "home": {"lat_deg": 47.0, "lon_deg": 8.0},
         "obstacles": [{"type": "box", "min": [4, 4, 0], "max": [6, 6, 4]}]}
    )  # fmt: skip
    assert column_clearance(stuck, stuck.start_enu_m) == 0.0  # a box under the start
    assert column_clearance(stuck, stuck.goal_enu_m) == pytest.approx(2.0 * 2**0.5)


def test_generate_writes_resumes_and_refuses(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "suite"
    folder = SuiteFolder(out, 11, 7)  # a half-written folder: three episodes done
    for index in (0, 1, 6):
        ep = generate_episode(11, index, MAPS)
        folder.add(ep.scenario, ep.entry)
    assert main(["scenarios", "generate", "--seed", "11", "--count", "7", "--out", str(out), "--workers", "1"]) == 0
    printed = capsys.readouterr().out
    assert "resuming, 3 of 7" in printed and "generating 4 episodes" in printed
    manifest = load_manifest(out / "manifest.json")
    assert manifest["format"] == "msf-suite/1" and manifest["seed"] == 11 and manifest["count"] == 7
    assert [e["index"] for e in manifest["episodes"]] == list(range(7))
    assert {t["key"]: t["episodes"] for t in manifest["tiers"]} == tier_counts(7)
    assert set(manifest["traffic_registry"]) == {i for e in manifest["episodes"] for i in e["traffic_registry"]}
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*(e["file"] for e in manifest["episodes"]), "manifest.json"]
    )
    first = json.loads((out / manifest["episodes"][2]["file"]).read_text())
    assert first == generate_episode(11, 2, MAPS).scenario
    assert main(["scenarios", "generate", "--seed", "11", "--count", "7", "--out", str(out)]) == 0
    assert "already complete" in capsys.readouterr().out
    for argv, field in (
        (["--seed", "12", "--count", "7", "--out", str(out)], "--out"),
        (["--seed", "11", "--count", "0", "--out", str(tmp_path / "x")], "--count"),
        (["--seed", "11", "--count", "3", "--out", str(tmp_path / "x"), "--workers", "0"], "--workers"),
        (["--seed", "11", "--count", "3", "--out", str(tmp_path / "x"), "--maps", str(tmp_path)], "--maps"),
    ):
        assert main(["scenarios", "generate", *argv]) == 2
        error = capsys.readouterr().err
        assert error.startswith(f"msf-gcs: error: {field}:") and error.count("\n") == 1, error
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    assert main(["scenarios", "generate", "--seed", "1", "--count", "2", "--out", str(tmp_path / "busy")]) == 2
    assert "not empty" in capsys.readouterr().err
    png = tmp_path / "episode.png"
    assert (
        main(["scenarios", "plot", str(out / manifest["episodes"][6]["file"]), "--out", str(png), "--certificate"]) == 0
    )
    assert png.stat().st_size > 10_000
