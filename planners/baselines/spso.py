"""Spherical-vector PSO (SPSO): Phung & Ha, "Safety-enhanced UAV path planning with spherical vector-based
particle swarm optimization", Applied Soft Computing 107 (2021) 107376; code ``duongpm/SPSO``.

The stand-in for the paper's "improved PSO" (ref. 52, never described in the text): the best-known public 3-D
UAV PSO variant. What makes it SPSO, and what is kept:

- the encoding: each particle is a chain of n = 10 legs ``(r, psi, phi)`` (``waypoints.SphericalChain``);
- the swarm: inertia 1 damped by 0.98 per iteration, c1 = c2 = 1.5, velocity limit 0.5 of each variable's range,
  velocity mirroring at the range limits (``pso.pso`` with these parameters).

Choices where the comparison needs them [R]: SPSO's own cost (5 J1 + threat + 10 altitude + smoothness over
cylinders on terrain) is replaced by the shared objective of every baseline, so all of them optimise the same
thing; the path is the chain's polyline (SPSO draws a smoothing spline through it for display only). SPSO's own
budget is 500 particles x 200 iterations = 1e5 evaluations; the shared budget uses 50 particles
(``pop=500, nfe=100000`` gives the source's setting).
"""

from __future__ import annotations

from dataclasses import dataclass

from planners.baselines.pso import PSOParams

__all__ = ["SPSOParams"]


@dataclass(frozen=True, kw_only=True)
class SPSOParams(PSOParams):
    """SPSO's swarm parameters (``PSOParams`` with the source's values)."""

    w_start: float = 1.0
    w_end: float = 1.0
    w_damping: float = 0.98
    c1: float = 1.5
    c2: float = 1.5
    v_max: float = 0.5
    mirror: bool = True
