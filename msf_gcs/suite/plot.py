"""A picture of one episode: the static map from above, the nominal path, every mover's track while the vehicle
flies, the certificate's trajectory, and the distance to the nearest mover over time (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Rectangle

from msf_gcs.suite.placement import Nominal
from planners import Box, Cylinder, Scenario, Sphere
from planners.dynamic import positions_enu_m
from planners.spacetime import Certificate

__all__ = ["plot_episode"]


def _distances(scenario: Scenario, times: np.ndarray, own: np.ndarray) -> np.ndarray:
    centres = positions_enu_m([d.motion for d in scenario.dynamic_obstacles], times)
    radii = np.array([d.radius_m for d in scenario.dynamic_obstacles])
    return np.asarray((np.linalg.norm(centres - own[:, None, :], axis=2) - radii).min(axis=1))


def _static(ax: Axes, scenario: Scenario) -> None:
    for o in scenario.obstacles:
        if isinstance(o, Box):
            (x0, y0, _), (x1, y1, _) = o.min_enu_m, o.max_enu_m
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.6", alpha=0.6, linewidth=0))
        elif isinstance(o, Cylinder):
            ax.add_patch(Circle(o.center_en_m, o.radius_m, color="0.6", alpha=0.6, linewidth=0))
        elif isinstance(o, Sphere):
            ax.add_patch(
                Circle((o.center_enu_m[0], o.center_enu_m[1]), o.radius_m, color="0.6", alpha=0.6, linewidth=0)
            )


def plot_episode(scenario: Scenario, nominal: Nominal, certificate: Certificate | None, out: str | Path) -> None:
    """Write the picture of an episode to ``out`` (PNG)."""
    fig, (top, dist) = plt.subplots(1, 2, figsize=(14, 6.2), gridspec_kw={"width_ratios": [1.1, 1.0]})
    _static(top, scenario)
    times = np.arange(nominal.depart_s, nominal.depart_s + nominal.duration_s, 0.05)
    own = nominal.position(times)
    colours = plt.get_cmap("tab20")
    if scenario.dynamic_obstacles:
        centres = positions_enu_m([d.motion for d in scenario.dynamic_obstacles], times)
        for k, obstacle in enumerate(scenario.dynamic_obstacles):
            track = centres[:, k, :]
            colour = colours(k % 20)
            top.plot(track[:, 0], track[:, 1], color=colour, linewidth=1.0, alpha=0.8)
            closest = int(np.argmin(np.linalg.norm(track - own, axis=1)))
            top.add_patch(
                Circle(
                    (track[closest, 0], track[closest, 1]), obstacle.radius_m, fill=False, color=colour, linewidth=1.4
                )
            )
            top.plot(*own[closest, :2], "x", color=colour, markersize=6)
    path = nominal.path_enu_m
    top.plot(path[:, 0], path[:, 1], color="tab:blue", linewidth=2.2, label="nominal path (cruise)")
    if certificate is not None and certificate.found:
        cert = certificate.path_enu_m
        top.plot(cert[:, 0], cert[:, 1], "--", color="tab:green", linewidth=1.8, label="certificate")
    top.plot(*path[0, :2], "o", color="k", label="start")
    top.plot(*path[-1, :2], "*", color="k", markersize=12, label="goal")
    (x0, y0, _), (x1, y1, _) = scenario.bounds.min_enu_m, scenario.bounds.max_enu_m
    top.set_xlim(x0, x1)
    top.set_ylim(y0, y1)
    top.set_aspect("equal")
    top.set_xlabel("east (m)")
    top.set_ylabel("north (m)")
    top.set_title("mover tracks while the vehicle flies; circle: mover at closest approach, x: vehicle")
    top.legend(loc="best", fontsize=8)
    if scenario.dynamic_obstacles:
        dist.plot(
            times - nominal.depart_s, _distances(scenario, times, own), color="tab:red", label="nominal (no avoidance)"
        )
        if certificate is not None and certificate.found:
            t_cert = np.arange(certificate.times_s[0], certificate.times_s[-1], 0.05)
            cert_pos = np.stack(
                [np.interp(t_cert, certificate.times_s, certificate.path_enu_m[:, a]) for a in range(3)], 1
            )
            dist.plot(
                t_cert - nominal.depart_s,
                _distances(scenario, t_cert, cert_pos),
                color="tab:green",
                label="certificate",
            )
    v = scenario.vehicle
    dist.axhline(v.radius_m, color="k", linewidth=1.0, linestyle=":", label=f"collision ({v.radius_m:g} m)")
    dist.axhline(v.r_safe_m, color="tab:green", linewidth=1.0, linestyle=":", label=f"r_safe ({v.r_safe_m:g} m)")
    dist.set_xlabel("time since departure (s)")
    dist.set_ylabel("surface distance to the nearest mover (m)")
    dist.set_ylim(bottom=min(-0.5, dist.get_ylim()[0]), top=max(4.0, v.r_safe_m + 1.0))
    dist.legend(loc="upper right", fontsize=8)
    dist.grid(alpha=0.3)
    fig.suptitle(scenario.name)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
