"""The plotly figure (plain JSON) of a plan and a flight: obstacles as one mesh per kind, the three plan stages,
the moving obstacles' circles, start and goal, and the flown track. Built in Python, drawn by plotly.js."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from planners import Box, Cylinder, Scenario, Sphere

__all__ = ["STAGE_TRACES", "flight_figure", "plan_figure"]

STAGE_TRACES = (
    ("search_enu_m", "grid search", "#777777", "dot", 3),
    ("pruned_enu_m", "inflection-point corrected", "#1f77b4", "dash", 4),
    ("smoothed_enu_m", "tangent-circle smoothed", "#d62728", "solid", 6),
)
_BOX_TRIANGLES = (
    (0, 1, 2),
    (0, 2, 3),
    (4, 5, 6),
    (4, 6, 7),
    (0, 1, 5),
    (0, 5, 4),
    (1, 2, 6),
    (1, 6, 5),
    (2, 3, 7),
    (2, 7, 6),
    (3, 0, 4),
    (3, 4, 7),
)
_SIDES = 20


class _Mesh:
    def __init__(self) -> None:
        self.x: list[float] = []
        self.y: list[float] = []
        self.z: list[float] = []
        self.i: list[int] = []
        self.j: list[int] = []
        self.k: list[int] = []

    def add(self, points: Sequence[tuple[float, float, float]], triangles: Sequence[tuple[int, int, int]]) -> None:
        base = len(self.x)
        for px, py, pz in points:
            self.x.append(round(px, 4))
            self.y.append(round(py, 4))
            self.z.append(round(pz, 4))
        for a, b, c in triangles:
            self.i.append(base + a)
            self.j.append(base + b)
            self.k.append(base + c)

    def trace(self, name: str, color: str) -> dict[str, Any]:
        return {
            "type": "mesh3d",
            "name": name,
            "x": self.x,
            "y": self.y,
            "z": self.z,
            "i": self.i,
            "j": self.j,
            "k": self.k,
            "color": color,
            "opacity": 0.45,
            "flatshading": True,
            "showlegend": True,
            "hoverinfo": "name",
        }


def _box(mesh: _Mesh, box: Box) -> None:
    (x0, y0, z0), (x1, y1, z1) = box.min_enu_m, box.max_enu_m
    corners = [
        (x0, y0, z0),
        (x1, y0, z0),
        (x1, y1, z0),
        (x0, y1, z0),
        (x0, y0, z1),
        (x1, y0, z1),
        (x1, y1, z1),
        (x0, y1, z1),
    ]
    mesh.add(corners, _BOX_TRIANGLES)


def _cylinder(mesh: _Mesh, c: Cylinder) -> None:
    cx, cy = c.center_en_m
    ring = [
        (cx + c.radius_m * math.cos(a), cy + c.radius_m * math.sin(a))
        for a in (2 * math.pi * s / _SIDES for s in range(_SIDES))
    ]
    points = [(x, y, c.z_min_m) for x, y in ring] + [(x, y, c.z_max_m) for x, y in ring]
    points += [(cx, cy, c.z_min_m), (cx, cy, c.z_max_m)]
    bottom, top = 2 * _SIDES, 2 * _SIDES + 1
    triangles = []
    for s in range(_SIDES):
        n = (s + 1) % _SIDES
        triangles += [(s, n, _SIDES + n), (s, _SIDES + n, _SIDES + s), (bottom, n, s), (top, _SIDES + s, _SIDES + n)]
    mesh.add(points, triangles)


def _sphere(mesh: _Mesh, s: Sphere, rings: int = 8) -> None:
    cx, cy, cz = s.center_enu_m
    points = []
    for r in range(rings + 1):
        polar = math.pi * r / rings
        for a in range(_SIDES):
            azimuth = 2 * math.pi * a / _SIDES
            points.append(
                (
                    cx + s.radius_m * math.sin(polar) * math.cos(azimuth),
                    cy + s.radius_m * math.sin(polar) * math.sin(azimuth),
                    cz + s.radius_m * math.cos(polar),
                )
            )
    triangles = []
    for r in range(rings):
        for a in range(_SIDES):
            p, q = r * _SIDES + a, r * _SIDES + (a + 1) % _SIDES
            triangles += [(p, q, q + _SIDES), (p, q + _SIDES, p + _SIDES)]
    mesh.add(points, triangles)


def _line(name: str, points: Sequence[Sequence[float]], color: str, dash: str, width: float) -> dict[str, Any]:
    return {
        "type": "scatter3d",
        "mode": "lines",
        "name": name,
        "x": [p[0] for p in points],
        "y": [p[1] for p in points],
        "z": [p[2] for p in points],
        "line": {"color": color, "dash": dash, "width": width},
    }


def plan_figure(
    scenario: Scenario, plan_doc: dict[str, Any], track: Sequence[Sequence[float]] | None = None, *, title: str = ""
) -> dict[str, Any]:
    """``{"data": [...], "layout": {...}}``; trace names: obstacle kinds, the three stages, ``flown`` (if given)."""
    meshes = {"box": _Mesh(), "cylinder": _Mesh(), "sphere": _Mesh()}
    for o in scenario.obstacles:
        if isinstance(o, Box):
            _box(meshes["box"], o)
        elif isinstance(o, Cylinder):
            _cylinder(meshes["cylinder"], o)
        else:
            _sphere(meshes["sphere"], o)
    data = [mesh.trace(f"obstacles: {kind}", "#8c8c8c") for kind, mesh in meshes.items() if mesh.x]
    for d in scenario.dynamic_obstacles:  # where each mover goes in its first minute (any motion type)
        positions, _ = d.states(np.linspace(0.0, 60.0, 241))
        data.append(_line(f"moving obstacle {d.id}", positions.tolist(), "#9467bd", "dot", 3))
    stages = plan_doc.get("stages", {})
    for key, name, color, dash, width in STAGE_TRACES:
        data.append(_line(name, stages.get(key, []), color, dash, width))
    s, g = scenario.start_enu_m, scenario.goal_enu_m
    data.append(
        {
            "type": "scatter3d",
            "mode": "markers",
            "name": "start / goal",
            "x": [s[0], g[0]],
            "y": [s[1], g[1]],
            "z": [s[2], g[2]],
            "marker": {"size": 5, "color": ["#2ca02c", "#9467bd"]},
        }
    )
    if track is not None:
        data.append(_line("flown", track, "#ff7f0e", "solid", 5))
    return {"data": data, "layout": _layout(scenario, title)}


def flight_figure(
    scenario: Scenario,
    plan_doc: dict[str, Any],
    track: Sequence[Sequence[float]],
    movers_seen: Sequence[dict[str, Sequence[float]]],
    *,
    title: str = "",
) -> dict[str, Any]:
    """A plan's figure with a flight on it: each moving obstacle's track as the ground saw it (ADS-B, from the
    recorded points' ``movers``), the movers now (one marker each: ``movers (ADS-B)``) and the flown track last.
    ``live`` names the indices of the traces a live page updates (``flown``, ``movers``)."""
    figure = plan_figure(scenario, plan_doc, None, title=title)
    data = figure["data"]
    seen: dict[str, list[Sequence[float]]] = {}
    for movers in movers_seen:
        for name, pos in movers.items():
            seen.setdefault(name, []).append(pos)
    for name in sorted(seen):
        data.append(_line(f"moving obstacle {name} (ADS-B)", seen[name], "#9467bd", "solid", 2))
    last = movers_seen[-1] if movers_seen else {}
    names = sorted(last)
    radius = {d.id: d.radius_m for d in scenario.dynamic_obstacles}
    data.append(
        {
            "type": "scatter3d",
            "mode": "markers+text",
            "name": "movers (ADS-B)",
            "x": [last[n][0] for n in names],
            "y": [last[n][1] for n in names],
            "z": [last[n][2] for n in names],
            "text": names,
            "marker": {"size": [max(6.0, 12.0 * radius.get(n, 0.5)) for n in names], "color": "#9467bd"},
        }
    )
    data.append(_line("flown", track, "#ff7f0e", "solid", 5))
    figure["live_traces"] = {"movers": len(data) - 2, "flown": len(data) - 1}
    return figure


def _layout(scenario: Scenario, title: str) -> dict[str, Any]:
    low, high = scenario.bounds.min_enu_m, scenario.bounds.max_enu_m
    spans = [h - lo for lo, h in zip(low, high, strict=True)]
    biggest = max(spans)
    return {
        "title": {"text": title or scenario.name},
        "margin": {"l": 0, "r": 0, "t": 40, "b": 0},
        "legend": {"x": 0, "y": 1},
        "scene": {
            "xaxis": {"title": {"text": "east (m)"}, "range": [low[0], high[0]]},
            "yaxis": {"title": {"text": "north (m)"}, "range": [low[1], high[1]]},
            "zaxis": {"title": {"text": "up (m)"}, "range": [low[2], high[2]]},
            "aspectmode": "manual",
            "aspectratio": {"x": spans[0] / biggest, "y": spans[1] / biggest, "z": spans[2] / biggest},
        },
    }
