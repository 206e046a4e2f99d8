"""The main job (``make demo``): plan the paper's maps with every pipeline planner, draw each plan, and write a
summary table with the paper's metrics and normalised cost (eqs. 38-43). The baselines are ``msf-gcs compare``'s."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from msf_gcs.plan_file import plan_to_dict, write_plan
from msf_gcs.plotting import plot_plan
from planners import PIPELINES, load_scenario, normalised_costs, plan

__all__ = ["run_demo"]

MAPS = ("paper-map1", "paper-map2", "paper-map3", "paper-map4", "paper-map5", "paper-map6")
_COLUMNS = ("map", "planner", "status", "length_m", "turning_points", "total_turn_deg", "height_std_m",
            "min_clearance_m", "expansions", "total_ms", "J")  # fmt: skip


def _row(name: str, planner: str, result: Any, cost: float) -> dict[str, Any]:
    m = result.metrics
    return {
        "map": name,
        "planner": planner,
        "status": result.status.value,
        "length_m": round(m.length_m, 3) if m else None,
        "turning_points": m.turning_points if m else None,
        "total_turn_deg": round(m.total_turn_deg, 1) if m else None,
        "height_std_m": round(m.height_std_m, 3) if m else None,
        "min_clearance_m": round(m.min_clearance_m, 3) if m else None,
        "expansions": result.expansions,
        "total_ms": round(result.timing_ms["total"], 2),
        "J": round(cost, 4),
    }


def _markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["| " + " | ".join(_COLUMNS) + " |", "|" + "---|" * len(_COLUMNS)]
    lines += ["| " + " | ".join("" if r[c] is None else str(r[c]) for c in _COLUMNS) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def run_demo(
    scenario_dir: Path,
    out_dir: Path,
    progress: Callable[[str], None] = print,
    maps: tuple[str, ...] = MAPS,
) -> list[dict[str, Any]]:
    """Plan each map with every planner; write ``out_dir/<map>-<planner>.json|png`` and the summary table."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    for index, name in enumerate(maps, start=1):
        scenario = load_scenario(scenario_dir / f"{name}.json")
        results = {p: plan(scenario, p) for p in PIPELINES}
        results = {p: plan(scenario, p) for p in PIPELINES}  # the second run is warm: its timing is reported
        metrics = [r.metrics for r in results.values() if r.metrics is not None]
        costs = normalised_costs(metrics) if len(metrics) == len(results) else [float("nan")] * len(results)
        by_cost = dict(zip(results, (float(c) for c in costs), strict=True))
        for planner, result in results.items():
            stem = out_dir / f"{name}-{planner}"
            write_plan(stem.with_suffix(".json"), plan_to_dict(result, scenario, {}))
            plot_plan(scenario, result.stages, stem.with_suffix(".png"), title=f"{name}: {planner}")
            rows.append(_row(name, planner, result, by_cost[planner]))
        best = min(by_cost, key=by_cost.__getitem__)
        mtpo = results["msf-mtpo"].metrics
        progress(
            f"[{index}/{len(maps)}] {name}: msf-mtpo {mtpo.length_m:.2f} m, {mtpo.turning_points} turning points, "
            f"{results['msf-mtpo'].timing_ms['total']:.1f} ms; lowest J: {best}"
            if mtpo
            else f"[{index}/{len(maps)}] {name}: msf-mtpo {results['msf-mtpo'].status.value}"
        )
    (out_dir / "summary.md").write_text(_markdown(rows), encoding="utf-8")
    (out_dir / "summary.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    return rows
