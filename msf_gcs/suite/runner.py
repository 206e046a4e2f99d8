"""Generate a suite's episodes, in a process pool when asked, writing each as it finishes."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from msf_gcs.suite.episode import generate_episode
from msf_gcs.suite.store import SuiteFolder

__all__ = ["MAP_NAMES", "Progress", "generate_suite", "read_maps"]

MAP_NAMES = ("paper-map1", "paper-map4", "paper-map5", "paper-map6")


@dataclass(frozen=True, kw_only=True)
class Progress:
    """One finished episode, for the progress display."""

    done: int
    total: int
    entry: dict[str, Any]
    elapsed_s: float


def read_maps(folder: Path) -> dict[str, dict[str, Any]]:
    """The paper's maps the tiers use, as raw ``msf-scenario/1`` mappings (``ValueError`` naming ``--maps``)."""
    maps = {}
    for name in MAP_NAMES:
        path = folder / f"{name}.json"
        try:
            maps[name] = json.loads(path.read_text(encoding="utf-8"))
        except OSError:
            raise ValueError(f"--maps: {str(folder)!r} has no readable {name}.json") from None
        except json.JSONDecodeError as error:
            raise ValueError(f"--maps: {name}.json is not JSON (line {error.lineno}: {error.msg})") from None
    return maps


_WORKER: dict[str, Any] = {}


def _init(seed: int, maps: Mapping[str, Mapping[str, Any]]) -> None:
    _WORKER["seed"], _WORKER["maps"] = seed, maps


def _one(index: int) -> tuple[dict[str, Any], dict[str, Any]]:
    episode = generate_episode(_WORKER["seed"], index, _WORKER["maps"])
    return episode.scenario, episode.entry


def generate_suite(
    folder: SuiteFolder,
    maps: Mapping[str, Mapping[str, Any]],
    *,
    workers: int = 1,
    progress: Callable[[Progress], None] | None = None,
) -> None:
    """Generate every episode ``folder`` still lacks; ``workers`` > 1 uses that many processes."""
    todo, start = folder.todo(), time.monotonic()
    finished = len(folder.done)

    def record(scenario: dict[str, Any], entry: dict[str, Any]) -> None:
        nonlocal finished
        folder.add(scenario, entry)
        finished += 1
        if progress is not None:
            progress(Progress(done=finished, total=folder.count, entry=entry, elapsed_s=time.monotonic() - start))

    if workers <= 1:
        _init(folder.seed, maps)
        for index in todo:
            record(*_one(index))
        return
    with ProcessPoolExecutor(max_workers=workers, initializer=_init, initargs=(folder.seed, maps)) as pool:
        pending: set[Future[tuple[dict[str, Any], dict[str, Any]]]] = set()
        queue = iter(todo)
        try:
            for index in queue:
                pending.add(pool.submit(_one, index))
                if len(pending) >= 2 * workers:
                    break
            while pending:
                ready, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in ready:
                    record(*future.result())
                    following = next(queue, None)
                    if following is not None:
                        pending.add(pool.submit(_one, following))
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
