"""Pictures of flown tracks: one episode from above with every avoider's track, the movers' true tracks while it
flew, and each avoider's distance to the nearest mover over time (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from msf_gcs.avoidbench.episode import EpisodeRun
from msf_gcs.plotting import _draw_footprints
from planners import load_scenario

__all__ = ["plot_runs"]


def plot_runs(scenario_file: Path, runs: dict[str, EpisodeRun], out: Path, title: str) -> None:
    """Draw the episode of ``scenario_file`` flown by each avoider in ``runs`` (kept runs) to ``out``."""
    scenario = load_scenario(scenario_file)
    fig, (top, dist) = plt.subplots(1, 2, figsize=(13, 5.8), gridspec_kw={"width_ratios": [1.3, 1.0]})
    _draw_footprints(top, scenario)
    first = next(iter(runs.values()))
    path = first.path_enu_m
    top.plot(path[:, 0], path[:, 1], "k--", linewidth=1.0, label="global path")
    truth = first.truth
    if truth is not None and truth.centres.shape[1]:
        t = np.asarray(truth.t)
        step = max(1, len(t) // 400)
        for i in range(truth.centres.shape[1]):
            centres = truth.centres[: len(t) : step, i]
            top.plot(centres[:, 0], centres[:, 1], color="tab:red", alpha=0.35, linewidth=0.8)
    colours = {"apf": "tab:blue", "position": "tab:orange", "none": "tab:gray", "orca": "tab:green"}
    for name, run in runs.items():
        if run.truth is None or run.controller is None:
            continue
        t = np.asarray(run.truth.t)
        pos = np.asarray(run.truth.pos)
        start = run.controller.follow_start_s
        mask = t >= start if np.isfinite(start) else np.zeros(len(t), dtype=bool)
        colour = colours.get(name)
        label = f"{name}: {run.row['outcome']}"
        top.plot(pos[mask, 0], pos[mask, 1], color=colour, linewidth=1.6, label=label)
        if run.truth.collided_at is not None:
            k = int(np.searchsorted(t, run.truth.collided_at))
            top.plot(pos[k, 0], pos[k, 1], "x", color=colour, markersize=10, markeredgewidth=2)
        gap = np.asarray(run.truth.dyn) - scenario.vehicle.radius_m
        dist.plot(t[mask], gap[mask], color=colour, label=name)
    dist.axhline(0.0, color="tab:red", linewidth=1.0, label="contact")
    dist.set_xlabel("simulation time (s)")
    dist.set_ylabel("clearance to the nearest mover (m)")
    dist.set_ylim(-0.5, 5.0)
    dist.legend(fontsize=8)
    top.set_aspect("equal")
    low, high = scenario.bounds.min_enu_m, scenario.bounds.max_enu_m
    top.set_xlim(low[0], high[0])
    top.set_ylim(low[1], high[1])
    top.set_xlabel("east (m)")
    top.set_ylabel("north (m)")
    top.legend(fontsize=8, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
