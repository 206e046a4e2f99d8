"""A suite folder on disk: one ``msf-scenario/1`` file per episode and ``manifest.json``, written so that an
interrupted run resumes and a folder of another suite is refused.

While generating, ``suite.json`` (the suite's identity: format, generator, seed, count) and ``episodes.jsonl``
(one manifest entry per finished episode, appended after its scenario file is complete) mark the folder as
half-written. At the end ``manifest.json`` is written (atomically) and both progress files are removed.

``manifest.json`` (``msf-suite/1``): ``seed``, ``count``, ``depart_s``, ``time_limit_factor``, ``tiers`` (per tier:
key, name, description, episodes, certified, nominal collisions), ``traffic_registry`` (callsign -> radius in m,
over all episodes; callsigns are unique per suite), ``default_radius_m`` (for unknown tracks) and ``episodes``
(per episode: index, file, tier, tier_name, world, movers, static_obstacles, depart_s, nominal_length_m,
nominal_time_s, nominal_min_distance_m, nominal_collides, certified, certificate {status, duration_s,
min_clearance_m, min_static_m, min_dynamic_m, expansions, time_limit_s, lattice, limits {the vehicle's: speed,
acceleration, course rate, climb angle}, measured {the same maxima measured on the certified trajectory}},
traffic, traffic_registry).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from msf_gcs.suite.episode import DEPART_S, TIME_LIMIT_FACTOR
from msf_gcs.suite.tiers import TIERS

__all__ = ["FORMAT", "GENERATOR", "SuiteFolder", "SuiteFolderError", "build_manifest", "load_manifest"]

FORMAT = "msf-suite/1"
GENERATOR = "msf-gcs scenarios generate 2"  # 2: take-off columns clear, kinodynamic certificates
DEFAULT_RADIUS_M = 1.0
_HEADER, _PROGRESS, _MANIFEST = "suite.json", "episodes.jsonl", "manifest.json"


class SuiteFolderError(ValueError):
    """The output folder cannot hold this suite (one-line message naming ``--out``)."""


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _identity(seed: int, count: int) -> dict[str, Any]:
    return {"format": FORMAT, "generator": GENERATOR, "seed": seed, "count": count}


class SuiteFolder:
    """The folder of suite (``seed``, ``count``): new, half-written (resumed) or complete."""

    def __init__(self, root: Path, seed: int, count: int) -> None:
        self.root, self.seed, self.count = root, seed, count
        self.done: dict[int, dict[str, Any]] = {}
        self.complete = False
        self._open()

    def _describe(self, data: dict[str, Any]) -> str:
        return f"seed {data.get('seed')}, count {data.get('count')}, {data.get('generator', 'unknown generator')}"

    def _open(self) -> None:
        root, wanted = self.root, _identity(self.seed, self.count)
        if root.exists() and not root.is_dir():
            raise SuiteFolderError(f"--out: {str(root)!r} is a file, not a folder")
        if (root / _MANIFEST).is_file():
            found = self._read_json(root / _MANIFEST)
            if {k: found.get(k) for k in wanted} != wanted:
                raise SuiteFolderError(f"--out: {str(root)!r} already holds another suite ({self._describe(found)})")
            self.complete = True
            return
        if (root / _HEADER).is_file():
            found = self._read_json(root / _HEADER)
            if found != wanted:
                raise SuiteFolderError(
                    f"--out: {str(root)!r} holds a half-written suite of {self._describe(found)}; "
                    f"resume it with those options or choose another folder"
                )
            self._load_progress()
            return
        if root.is_dir() and any(root.iterdir()):
            raise SuiteFolderError(f"--out: {str(root)!r} is not empty and holds no suite; choose an empty folder")
        root.mkdir(parents=True, exist_ok=True)
        _write_atomic(root / _HEADER, json.dumps(wanted) + "\n")
        (root / _PROGRESS).write_text("", encoding="utf-8")

    @staticmethod
    def _read_json(path: Path, option: str = "--out") -> dict[str, Any]:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except OSError as error:
            raise SuiteFolderError(f"{option}: cannot read {str(path)!r}: {error.strerror or error}") from None
        except json.JSONDecodeError as error:
            raise SuiteFolderError(f"{option}: {str(path)!r} is not JSON (line {error.lineno}: {error.msg})") from None
        if not isinstance(data, dict):
            raise SuiteFolderError(f"{option}: {str(path)!r} is not a suite file")
        return data

    def _load_progress(self) -> None:
        lines = (self.root / _PROGRESS).read_text(encoding="utf-8").splitlines()
        for line in lines:
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by an interruption: that episode is simply redone
            if isinstance(entry, dict) and (self.root / str(entry.get("file"))).is_file():
                self.done[int(entry["index"])] = entry

    def todo(self) -> list[int]:
        """Indices still to generate."""
        return [] if self.complete else [i for i in range(self.count) if i not in self.done]

    def add(self, scenario: dict[str, Any], entry: dict[str, Any]) -> None:
        """Write one episode's scenario file, then record it as done."""
        _write_atomic(self.root / entry["file"], json.dumps(scenario, indent=1) + "\n")
        with (self.root / _PROGRESS).open("a", encoding="utf-8") as progress:
            progress.write(json.dumps(entry, separators=(",", ":")) + "\n")
        self.done[int(entry["index"])] = entry

    def finish(self) -> dict[str, Any]:
        """Write ``manifest.json`` (when every episode is done) and drop the progress files."""
        if self.complete:
            return load_manifest(self.root / _MANIFEST, "--out")
        manifest = build_manifest(self.seed, self.count, (self.done[i] for i in range(self.count)))
        _write_atomic(self.root / _MANIFEST, json.dumps(manifest, indent=1) + "\n")
        for name in (_HEADER, _PROGRESS):
            (self.root / name).unlink(missing_ok=True)
        self.complete = True
        return manifest


def build_manifest(seed: int, count: int, entries: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """The ``msf-suite/1`` manifest of finished episodes (in index order)."""
    episodes = sorted(entries, key=lambda e: int(e["index"]))
    tiers = []
    for tier in TIERS:
        mine = [e for e in episodes if e["tier"] == tier.key]
        tiers.append(
            {
                "key": tier.key,
                "name": tier.name,
                "description": tier.description,
                "episodes": len(mine),
                "certified": sum(bool(e["certified"]) for e in mine),
                "nominal_collides": sum(bool(e["nominal_collides"]) for e in mine),
            }
        )
    registry = {callsign: radius for e in episodes for callsign, radius in e["traffic_registry"].items()}
    return {
        **_identity(seed, count),
        "depart_s": DEPART_S,
        "time_limit_factor": TIME_LIMIT_FACTOR,
        "tiers": tiers,
        "default_radius_m": DEFAULT_RADIUS_M,
        "traffic_registry": registry,
        "episodes": episodes,
    }


def load_manifest(path: Path, option: str = "--scenarios") -> dict[str, Any]:
    """Read a suite's ``manifest.json`` (a ``ValueError`` whose one-line message starts with ``option``)."""
    data = SuiteFolder._read_json(path, option)
    if data.get("format") != FORMAT or not isinstance(data.get("episodes"), list):
        raise SuiteFolderError(f"{option}: {str(path)!r} is not an {FORMAT} manifest")
    return data
