"""Statistics of a comparison (the harness note, Sec. 7.4-7.5): per (map, method) summaries with a Wilson
interval for the success rate, the paper's normalised cost J over a named compared set, Wilcoxon tests against
MSF-MTPO with Holm's correction, ranks across maps with Friedman's test, and the paper's reduction sentence.

Quality statistics use the successful (exact) runs only; a method with none on a map has no value there.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from planners import PathMetrics, normalised_costs

__all__ = [
    "QUALITY",
    "friedman_ranks",
    "holm",
    "paper_j",
    "reductions",
    "representative",
    "summarise",
    "wilcoxon_vs",
    "wilson",
]

QUALITY = ("length_m", "turning_points", "tp5", "total_turn_deg", "height_std_m", "safety_cost", "time_ms")

Row = Mapping[str, Any]


def wilson(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); ``(0, 1)`` when ``n == 0``."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (same order as given)."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def _values(rows: Iterable[Row], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows if r["success"] and r.get(key) is not None], dtype=np.float64)


def summarise(rows: Sequence[Row]) -> dict[str, Any]:
    """Runs, successes, the success rate with its Wilson interval, and median/IQR/min/max of each quality metric."""
    n = len(rows)
    k = sum(1 for r in rows if r["success"])
    lo, hi = wilson(k, n)
    out: dict[str, Any] = {"runs": n, "successes": k, "success_rate": k / n if n else 0.0, "success_ci": (lo, hi)}
    for key in QUALITY:
        v = _values(rows, key) if key != "time_ms" else np.array([r["time_ms"] for r in rows], dtype=np.float64)
        if len(v) == 0:
            out[key] = None
            continue
        q1, med, q3 = np.percentile(v, [25, 50, 75])
        out[key] = {"median": float(med), "iqr": float(q3 - q1), "min": float(v.min()), "max": float(v.max())}
    return out


def representative(rows: Sequence[Row]) -> Row | None:
    """The successful run of median length (the lower median), which stands for the method in J and figures."""
    ok = sorted((r for r in rows if r["success"]), key=lambda r: (r["length_m"], r.get("seed", 0)))
    return ok[(len(ok) - 1) // 2] if ok else None


def _as_metrics(row: Row) -> PathMetrics:
    return PathMetrics(
        length_m=row["length_m"],
        height_std_m=row["height_std_m"],
        total_turn_deg=row["total_turn_deg"],
        min_clearance_m=row["min_clearance_m"],
        turning_points=row["turning_points"],
        max_vertex_turn_deg=row["max_vertex_turn_deg"],
        max_pitch_deg=row["max_pitch_deg"],
        expansions=row["work"],
    )


def paper_j(representatives: Mapping[str, Row | None]) -> dict[str, float | None]:
    """Paper eqs. 42-43 (weights 0.25) over the methods that have a representative run; ``None`` for the others.
    J depends on the set: each J_i is divided by its sum over the set."""
    present = {name: row for name, row in representatives.items() if row is not None}
    out: dict[str, float | None] = {name: None for name in representatives}
    if present:
        costs = normalised_costs([_as_metrics(r) for r in present.values()])
        out.update({name: float(c) for name, c in zip(present, costs, strict=True)})
    return out


def wilcoxon_vs(rows: Sequence[Row], reference: float, key: str) -> float | None:
    """Two-sided one-sample Wilcoxon signed-rank p-value of the successful runs' ``key`` minus a deterministic
    reference (MSF-MTPO's value); ``None`` with fewer than 5 runs. All differences zero: p = 1."""
    v = _values(rows, key)
    if len(v) < 5:
        return None
    d = v - reference
    if np.all(d == 0):
        return 1.0
    return float(stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)


def friedman_ranks(table: Mapping[str, Mapping[str, float | None]]) -> tuple[dict[str, float], float | None, list[str]]:
    """Average ranks (1 = lowest value) of the methods over the maps where all of them have a value, and
    Friedman's p-value. ``table[map][method]``; methods without a value on some map are left out (listed)."""
    maps = list(table)
    methods = sorted({m for row in table.values() for m in row})
    complete = [m for m in methods if all(table[k].get(m) is not None for k in maps)]
    left_out = [m for m in methods if m not in complete]
    if not complete or not maps:
        return {}, None, left_out
    values = np.array([[float(table[k][m]) for m in complete] for k in maps])  # type: ignore[arg-type]
    ranks = np.array([stats.rankdata(row) for row in values])
    average = {m: float(r) for m, r in zip(complete, ranks.mean(axis=0), strict=True)}
    p = None
    if len(complete) >= 3 and len(maps) >= 2:
        p = float(stats.friedmanchisquare(*values.T).pvalue)
    return average, p, left_out


def reductions(ours: Mapping[str, float], theirs: Mapping[str, float | None]) -> dict[str, float | None]:
    """MSF-MTPO's reduction ``(b - m) / b`` in % against a baseline, over the maps where both have a value:
    the mean of the per-map reductions and the ratio of the sums; ``maps`` is how many maps count."""
    maps = [k for k, v in theirs.items() if v is not None and k in ours and v > 0]
    if not maps:
        return {"mean_pct": None, "sum_pct": None, "maps": 0}
    b = np.array([float(theirs[k]) for k in maps])  # type: ignore[arg-type]
    m = np.array([ours[k] for k in maps])
    return {
        "mean_pct": float(np.mean((b - m) / b) * 100),
        "sum_pct": float((b.sum() - m.sum()) / b.sum() * 100),
        "maps": len(maps),
    }
