"""``msf-gcs avoid-bench``: every episode of a suite with every avoider, in worker processes, resumable.

The output folder holds ``bench.json`` (what is being run: the suite's seed and count, the avoiders and options),
``runs.jsonl`` (one row per finished run, appended and flushed as runs finish), ``summary.json``, ``summary.md``
and ``pictures/``. Running again on the same folder skips the runs already in ``runs.jsonl`` (a half-written last
line is dropped); a folder of another suite or other options is refused with one line naming ``--out``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from msf_gcs.avoidbench.episode import run_episode
from msf_gcs.avoidbench.report import markdown, summarise
from msf_gcs.suite import TIERS, load_manifest

__all__ = ["BenchFolderError", "BenchOptions", "run_bench"]

FORMAT = "msf-avoid-bench/1"


class BenchFolderError(ValueError):
    """The output folder belongs to another benchmark (one line naming ``--out``)."""


BenchOptions = dict[str, Any]  # avoiders, loss, registry, episodes, replan_latency_s, adsb_latency_s

_manifest_cache: dict[str, dict[str, Any]] = {}


def _worker(
    suite: str, index: int, avoider: str, loss: float, registry: bool, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    manifest = _manifest_cache.get(suite)
    if manifest is None:
        manifest = _manifest_cache[suite] = load_manifest(Path(suite) / "manifest.json")
    entry = next(e for e in manifest["episodes"] if e["index"] == index)
    return run_episode(Path(suite), entry, manifest, avoider, loss=loss, registry=registry, **(extra or {})).row


def _extra(options: BenchOptions) -> dict[str, Any]:
    """The optional episode settings (``replan_latency_s``, ``adsb_latency_s``) that are set."""
    extra: dict[str, Any] = {}
    if options.get("replan_latency_s"):
        extra["replan_latency_s"] = float(options["replan_latency_s"])
    if options.get("adsb_latency_s") is not None:
        extra["adsb_latency_s"] = float(options["adsb_latency_s"])
    return extra


def _identity(manifest: dict[str, Any], options: BenchOptions) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "suite": {"seed": manifest["seed"], "count": manifest["count"], "generator": manifest.get("generator")},
        "avoiders": list(options["avoiders"]),
        "loss": options.get("loss", 0.0),
        "registry": options.get("registry", True),
        "episodes": options.get("episodes"),
        **_extra(options),  # only when set: a folder of an older run still resumes
    }


def _read_rows(path: Path) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    if not path.exists():
        return rows
    lines = path.read_text(encoding="utf-8").splitlines()
    for line in lines:
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            break  # a half-written last line from an interrupted run
    path.write_text("".join(json.dumps(r, separators=(",", ":")) + "\n" for r in rows), encoding="utf-8")
    return rows


def _open_folder(out: Path, identity: dict[str, Any]) -> list[dict[str, Any]]:
    out.mkdir(parents=True, exist_ok=True)
    header = out / "bench.json"
    if header.exists():
        try:
            old = json.loads(header.read_text(encoding="utf-8"))
        except json.JSONDecodeError:
            raise BenchFolderError(f"--out: {out} has an unreadable bench.json") from None
        if old != identity:
            raise BenchFolderError(f"--out: {out} holds another benchmark ({old.get('suite')}, {old.get('avoiders')})")
    elif any(out.iterdir()):
        raise BenchFolderError(f"--out: {out} is not empty and holds no bench.json")
    else:
        header.write_text(json.dumps(identity, indent=1) + "\n", encoding="utf-8")
    return _read_rows(out / "runs.jsonl")


def run_bench(
    suite_dir: Path,
    out: Path,
    options: BenchOptions,
    *,
    workers: int = 2,
    progress: Callable[[int, int, dict[str, Any] | None], None] | None = None,
    command: str = "msf-gcs avoid-bench",
) -> dict[str, Any]:
    """Run what is missing, then write the summary; returns it."""
    manifest = load_manifest(suite_dir / "manifest.json")
    episodes: Sequence[int] = options.get("episodes") or [e["index"] for e in manifest["episodes"]]
    identity = _identity(manifest, {**options, "episodes": list(episodes) if options.get("episodes") else None})
    rows = _open_folder(out, identity)
    done = {(r["index"], r["avoider"]) for r in rows}
    todo = [(i, a) for i in episodes for a in options["avoiders"] if (i, a) not in done]
    total = len(todo) + len(done)
    if progress is not None:
        progress(len(done), total, None)
    loss, registry = float(options.get("loss", 0.0)), bool(options.get("registry", True))
    extra = _extra(options)
    with (out / "runs.jsonl").open("a", encoding="utf-8") as sink:

        def record(row: dict[str, Any]) -> None:
            rows.append(row)
            sink.write(json.dumps(row, separators=(",", ":"), allow_nan=False) + "\n")
            sink.flush()
            if progress is not None:
                progress(len(rows), total, row)

        if workers <= 1:
            for index, avoider in todo:
                record(_worker(str(suite_dir), index, avoider, loss, registry, extra))
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                pending: set[Future[dict[str, Any]]] = set()
                queue = list(todo)
                while queue or pending:
                    while queue and len(pending) < 2 * workers:
                        index, avoider = queue.pop(0)
                        pending.add(pool.submit(_worker, str(suite_dir), index, avoider, loss, registry, extra))
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in finished:
                        record(future.result())
    wanted = {(i, a) for i in episodes for a in options["avoiders"]}
    rows = sorted((r for r in rows if (r["index"], r["avoider"]) in wanted), key=lambda r: (r["index"], r["avoider"]))
    r_safe = _r_safe(suite_dir, manifest)
    summary = {"command": command, **identity, **summarise(rows, r_safe)}
    _write(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    _write(out / "summary.md", markdown(summary, {t.key: t.name for t in TIERS}, command))
    return summary


def _r_safe(suite_dir: Path, manifest: dict[str, Any]) -> float | None:
    from planners import load_scenario

    if not manifest["episodes"]:
        return None
    return load_scenario(suite_dir / manifest["episodes"][0]["file"]).vehicle.r_safe_m


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
