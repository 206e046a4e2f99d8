"""Pictures of plans and flights: the obstacles, the path stages, a flown track and the moving obstacles' tracks,
in 3-D and from above (matplotlib, headless Agg backend)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Patch, Rectangle
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from planners import Box, Cylinder, Scenario, Sphere

__all__ = ["plot_plan"]

_STAGE_STYLE = {
    "search": ("0.45", ":", 1.2, "grid search"),
    "pruned": ("tab:blue", "--", 1.4, "inflection-point corrected"),
    "smoothed": ("tab:red", "-", 2.2, "tangent-circle smoothed"),
    "flown": ("tab:orange", "-", 1.6, "flown (simulator log)"),
}


def _box_faces(low: Sequence[float], high: Sequence[float]) -> list[list[tuple[float, float, float]]]:
    x0, y0, z0 = low
    x1, y1, z1 = high
    c = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0), (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    quads = [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 3, 7, 4)]
    return [[c[i] for i in q] for q in quads]


def _draw_obstacles(ax: Any, scenario: Scenario) -> None:
    faces: list[list[tuple[float, float, float]]] = []
    theta = np.linspace(0, 2 * np.pi, 24)
    for o in scenario.obstacles:
        if isinstance(o, Box):
            faces.extend(_box_faces(o.min_enu_m, o.max_enu_m))
        elif isinstance(o, Cylinder):
            z = np.array([o.z_min_m, o.z_max_m])
            t, zz = np.meshgrid(theta, z)
            ax.plot_surface(
                o.center_en_m[0] + o.radius_m * np.cos(t), o.center_en_m[1] + o.radius_m * np.sin(t), zz,
                color="tab:gray", alpha=0.35, linewidth=0,
            )  # fmt: skip
        elif isinstance(o, Sphere):
            u, v = np.meshgrid(theta, np.linspace(0, np.pi, 12))
            c = o.center_enu_m
            ax.plot_surface(
                c[0] + o.radius_m * np.cos(u) * np.sin(v), c[1] + o.radius_m * np.sin(u) * np.sin(v),
                c[2] + o.radius_m * np.cos(v), color="tab:gray", alpha=0.35, linewidth=0,
            )  # fmt: skip
    if faces:
        ax.add_collection3d(Poly3DCollection(faces, facecolor="tab:gray", edgecolor="0.3", linewidth=0.2, alpha=0.25))


def _draw_footprints(ax: Axes, scenario: Scenario) -> None:
    for o in scenario.obstacles:
        patch: Patch
        if isinstance(o, Box):
            patch = Rectangle(o.min_enu_m[:2], o.max_enu_m[0] - o.min_enu_m[0], o.max_enu_m[1] - o.min_enu_m[1])
            shade = o.max_enu_m[2]
        elif isinstance(o, Cylinder):
            patch = Circle(o.center_en_m, o.radius_m)
            shade = o.z_max_m
        else:
            patch = Circle(o.center_enu_m[:2], o.radius_m)
            shade = o.center_enu_m[2] + o.radius_m
        top = max(scenario.bounds.max_enu_m[2], 1e-9)
        patch.set_facecolor(str(0.85 - 0.55 * min(max(shade / top, 0.0), 1.0)))
        patch.set_edgecolor("0.3")
        patch.set_linewidth(0.3)
        ax.add_patch(patch)


def _stage_lines(ax: Axes, stages: Mapping[str, npt.NDArray[np.float64]], dims: int) -> None:
    for name, points in stages.items():
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) == 0:
            continue
        color, style, width, label = _STAGE_STYLE.get(name, ("tab:green", "-", 1.5, name))
        coords = [pts[:, k] for k in range(dims)]
        ax.plot(*coords, linestyle=style, color=color, linewidth=width, label=label, zorder=10)


_MOVER_COLORS = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")


def _mover_lines(ax: Axes, movers: Mapping[str, npt.NDArray[np.float64]], dims: int) -> None:
    """Each moving obstacle's track (dotted) and where it was at the end (a ring)."""
    for index, (name, points) in enumerate(sorted(movers.items())):
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) == 0:
            continue
        color = _MOVER_COLORS[index % len(_MOVER_COLORS)]
        ax.plot(*[pts[:, k] for k in range(dims)], linestyle=":", color=color, linewidth=1.3,
                label=f"moving obstacle {name}", zorder=9)  # fmt: skip
        ax.plot(*[pts[-1:, k] for k in range(dims)], "o", color=color, markerfacecolor="none", zorder=9)


def plot_plan(
    scenario: Scenario,
    stages: Mapping[str, npt.NDArray[np.float64]],
    out_path: str | Path,
    *,
    title: str = "",
    movers: Mapping[str, npt.NDArray[np.float64]] | None = None,
) -> None:
    """Draw the obstacles, start, goal and each given stage to a PNG: a 3-D view and a top view (obstacles
    shaded by height). ``stages`` maps ``search``, ``pruned``, ``smoothed`` (or ``flown``) to (N, 3) ENU points;
    ``movers`` maps moving obstacles' ids to their tracks over the same time, (N, 3) ENU points."""
    fig = plt.figure(figsize=(15, 7))
    ax = fig.add_subplot(1, 2, 1, projection="3d", computed_zorder=False)
    _draw_obstacles(ax, scenario)
    _stage_lines(ax, stages, 3)
    _mover_lines(ax, movers or {}, 3)
    s, g = scenario.start_enu_m, scenario.goal_enu_m
    ax.scatter(*s, color="tab:green", s=60, marker="o", label="start", depthshade=False, zorder=11)
    ax.scatter(*g, color="tab:purple", s=80, marker="*", label="goal", depthshade=False, zorder=11)
    low, high = scenario.bounds.min_enu_m, scenario.bounds.max_enu_m
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect((high[0] - low[0], high[1] - low[1], high[2] - low[2]))
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("up (m)")
    ax.view_init(elev=35, azim=-125)
    ax.legend(loc="upper left", fontsize=8)
    top = fig.add_subplot(1, 2, 2)
    _draw_footprints(top, scenario)
    _stage_lines(top, stages, 2)
    _mover_lines(top, movers or {}, 2)
    top.plot(s[0], s[1], "o", color="tab:green", zorder=11)
    top.plot(g[0], g[1], "*", color="tab:purple", markersize=12, zorder=11)
    top.set_xlim(low[0], high[0])
    top.set_ylim(low[1], high[1])
    top.set_aspect("equal")
    top.set_xlabel("east (m)")
    top.set_ylabel("north (m)")
    top.set_title("top view (darker = taller)")
    fig.suptitle(title or scenario.name)
    fig.tight_layout()
    fig.savefig(out_path, dpi=100)
    plt.close(fig)
