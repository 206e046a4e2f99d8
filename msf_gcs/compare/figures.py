"""Pictures of a comparison (matplotlib, Agg): per map the representative path of each method in 3-D and from
above (like the paper's Figs. 11-12), box plots per metric over the maps, and the optimisers' convergence."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from msf_gcs.compare.methods import METHODS
from msf_gcs.plotting import _draw_footprints, _draw_obstacles
from planners import Scenario

__all__ = ["draw_all"]

_BOX_METRICS = (("length_m", "length (m)"), ("turning_points", "turning points"), ("tp5", "turning points > 5°"),
                ("total_turn_deg", "total turn (°)"), ("time_ms", "time (ms, log)"))  # fmt: skip


def _colours(methods: Sequence[str]) -> dict[str, Any]:
    cmap = plt.get_cmap("tab20")
    order = [*range(0, 20, 2), *range(1, 20, 2)]  # the ten strong colours first, then their light partners
    return {m: cmap(order[i % 20]) for i, m in enumerate(methods)}


def _path_of(a: Mapping[str, Any], k: str, m: str) -> tuple[np.ndarray | None, bool]:
    """The representative successful path, else the median-length infeasible one (drawn dashed)."""
    rep = a["reps"][k, m]
    if rep is not None:
        return np.asarray(rep["path"]), True
    tried = sorted((r for r in a["by"][k, m] if r["path"]), key=lambda r: r["length_m"])
    return (np.asarray(tried[(len(tried) - 1) // 2]["path"]), False) if tried else (None, False)


def draw_paths(a: Mapping[str, Any], k: str, scenario: Scenario, methods: Sequence[str], out: Path) -> None:
    colours = _colours(methods)
    fig = plt.figure(figsize=(16, 7.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d", computed_zorder=False)
    top = fig.add_subplot(1, 2, 2)
    _draw_obstacles(ax, scenario)
    _draw_footprints(top, scenario)
    for m in methods:
        path, ok = _path_of(a, k, m)
        if path is None:
            continue
        style = "-" if ok else ":"
        width = 2.6 if m == "msf-mtpo" else 1.3
        label = METHODS[m].label + ("" if ok else " (infeasible)")
        ax.plot(path[:, 0], path[:, 1], path[:, 2], style, color=colours[m], linewidth=width, label=label, zorder=10)
        top.plot(path[:, 0], path[:, 1], style, color=colours[m], linewidth=width, zorder=10)
    low, high = scenario.bounds.min_enu_m, scenario.bounds.max_enu_m
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect((high[0] - low[0], high[1] - low[1], high[2] - low[2]))
    ax.view_init(elev=35, azim=-125)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("up (m)")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    top.set_xlim(low[0], high[0])
    top.set_ylim(low[1], high[1])
    top.set_aspect("equal")
    top.set_title("top view (darker = taller); dotted: best-effort path of a method with no feasible run")
    fig.suptitle(f"{k}: the median-length path of each method")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def draw_boxes(a: Mapping[str, Any], key: str, label: str, out: Path) -> None:
    maps, methods = a["maps"], a["methods"]
    colours = _colours(methods)
    fig, axes = plt.subplots(len(maps), 1, figsize=(max(10, 0.6 * len(methods)), 2.6 * len(maps)), squeeze=False)
    for ax, k in zip(axes[:, 0], maps, strict=True):
        data, names, cols = [], [], []
        for m in methods:
            v = [r[key] for r in a["by"][k, m] if (r["success"] or key == "time_ms") and r.get(key) is not None]
            if v:
                data.append(v)
                names.append(METHODS[m].label)
                cols.append(colours[m])
        if not data:
            continue
        parts = ax.boxplot(data, patch_artist=True, widths=0.6)
        for patch, c in zip(parts["boxes"], cols, strict=True):
            patch.set_facecolor(c)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=35, ha="right", fontsize=7)
        ax.set_ylabel(k, fontsize=8)
        if key == "time_ms":
            ax.set_yscale("log")
    fig.suptitle(f"{label}: successful runs per method and map" if key != "time_ms" else f"{label}: all runs")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def draw_convergence(a: Mapping[str, Any], k: str, out: Path) -> bool:
    optimisers = [m for m in a["methods"] if METHODS[m].uses_nfe]
    colours = _colours(a["methods"])
    fig, ax = plt.subplots(figsize=(9, 5.5))
    drawn = False
    for m in optimisers:
        traces = [np.asarray(r["convergence"]) for r in a["by"][k, m] if r["convergence"]]
        if not traces:
            continue
        grid = np.linspace(max(t[0, 0] for t in traces), min(t[-1, 0] for t in traces), 60)
        values = np.array([np.interp(grid, t[:, 0], t[:, 1]) for t in traces])
        q1, med, q3 = np.percentile(values, [25, 50, 75], axis=0)
        ax.plot(grid, med, color=colours[m], label=METHODS[m].label)
        ax.fill_between(grid, q1, q3, color=colours[m], alpha=0.15)
        drawn = True
    ax.set_yscale("log")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("best objective F (median, IQR band)")
    ax.set_title(f"{k}: convergence of the optimisers (F > map diagonal: some leg still infeasible)")
    if drawn:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return drawn


def draw_all(a: Mapping[str, Any], scenarios: Mapping[str, Scenario], out_dir: Path) -> list[Path]:
    """Write every picture into ``out_dir``; return their paths."""
    written = []
    shown = [m for m in a["methods"] if METHODS[m].group == "paper" or m in ("theta-star", "ompl-bit-star-10s")]
    for k in a["maps"]:
        path = out_dir / f"paths-{k}.png"
        draw_paths(a, k, scenarios[k], shown, path)
        written.append(path)
        conv = out_dir / f"convergence-{k}.png"
        if draw_convergence(a, k, conv):
            written.append(conv)
    for key, label in _BOX_METRICS:
        path = out_dir / f"box-{key}.png"
        draw_boxes(a, key, label, path)
        written.append(path)
    return written
