"""``msf-gcs scenarios random``: fresh seeded maps of the paper's two static classes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from msf_gcs.cli import main
from msf_gcs.compare.maps import paper_class_map
from planners import load_scenario


@pytest.mark.parametrize(("kind", "size", "count"), [("paper20", [20, 20, 20], 100), ("paper50", [50, 50, 20], 500)])
def test_maps_have_the_class_shape_and_clear_columns(kind: str, size: list[int], count: int) -> None:
    data = paper_class_map(kind, 1000)
    scenario = load_scenario(data)
    assert list(scenario.bounds.max_enu_m) == size and len(scenario.obstacles) == count
    boxes = np.array([[*o["min"], *o["max"]] for o in data["obstacles"]], dtype=float)
    assert np.all(boxes[:, 2] == 0) and np.all(boxes[:, 5] >= 1) and np.all(boxes[:, 5] <= size[2])
    assert set(np.unique(boxes[:, 3] - boxes[:, 0])) <= {1, 2} and np.all(boxes[:, 3:5] <= size[:2])
    for point in (data["start"], data["goal"]):
        dx = np.maximum.reduce([boxes[:, 0] - point[0], np.zeros(count), point[0] - boxes[:, 3]])
        dy = np.maximum.reduce([boxes[:, 1] - point[1], np.zeros(count), point[1] - boxes[:, 4]])
        assert np.hypot(dx, dy).min() >= 2.0


def test_same_seed_same_map_other_seed_other_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    for path, seed in ((a, "7"), (b, "7"), (c, "8")):
        assert main(["scenarios", "random", "--kind", "paper20", "--seed", seed, "--out", str(path)]) == 0
    assert a.read_text() == b.read_text() != c.read_text()
    assert "wrote" in capsys.readouterr().out
    assert main(["scenarios", "random", "--kind", "paper50", "--seed", "3"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["name"] == "paper50-s3" and load_scenario(printed).name == "paper50-s3"


def test_bad_options_are_one_line_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios", "random", "--kind", "paper20", "--seed", "-1"]) == 2
    err = capsys.readouterr().err
    assert err == "msf-gcs: error: seed: must be an integer >= 0, got -1\n"
    with pytest.raises(SystemExit) as exit_info:
        main(["scenarios", "random", "--kind", "paper30", "--seed", "1"])
    assert exit_info.value.code == 2
