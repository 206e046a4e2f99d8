"""The methods a comparison can run: MSF-MTPO, the paper's eight baselines, variants, peers and ablations.

Every method is a planner name and fixed parameters, run through ``planners.plan`` (the registry) or
``planners.plan_baseline`` (peers wrapping another library), so every path meets the same collision checker and end
check. Groups:

- ``paper``: the paper's comparison set ("paper-9"): MSF-MTPO and the eight baselines as the paper lists them
  (conventional A*, improved A*, improved RRT reported raw, improved PSO = SPSO, ICSSA, BA, IWOA, MISAO);
- ``variant``: the same baselines another way (improved RRT with the paper's shortcutting, standard PSO);
- ``peer``: what a user would pick instead (Theta*, Lazy Theta*, CMA-ES, OMPL RRT*, Informed RRT*, BIT*);
- ``ablation``: MSF-MTPO with a part removed or changed (A* instead of bidirectional A*; 98 moves).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from msf_gcs.compare.peers import available_peers
from planners import PLANNERS, PlanResult, Scenario, plan, plan_baseline
from planners.baselines import BASELINES, Baseline

__all__ = ["GROUPS", "METHODS", "PAPER_SET", "Method", "methods_available", "run_method"]

GROUPS = ("paper", "variant", "peer", "ablation")


@dataclass(frozen=True, kw_only=True)
class Method:
    """One row of the comparison.

    Attributes
    ----------
    planner
        A registered planner (``planners.PLANNERS``) or a peer of ``peers.available_peers``.
    params
        Fixed parameters of the method (overriding the planner's defaults).
    group
        ``paper``, ``variant``, ``peer`` or ``ablation``.
    label
        The name in tables and figures.
    uses_nfe
        An optimiser: ``--nfe`` sets its evaluation budget.
    samples_from_nfe
        A sampling planner whose sample budget ``--nfe`` sets (the note's budgets are the same number,
        2e4 evaluations or 2e4 samples).
    max_seeds
        Run at most this many seeds (the 10 s OMPL rows, to keep a full run within the hour); ``None``: all.
    """

    planner: str
    params: dict[str, Any] = field(default_factory=dict)
    group: str = "paper"
    label: str = ""
    uses_nfe: bool = False
    samples_from_nfe: bool = False
    max_seeds: int | None = None

    @property
    def stochastic(self) -> bool:
        """Runs once per seed (a deterministic method runs once per map)."""
        spec = BASELINES.get(self.planner) or available_peers().get(self.planner)
        return bool(spec is not None and spec.stochastic)

    @property
    def reproducible(self) -> bool:
        """The same seed gives the same path (time-bounded anytime planners do not)."""
        return not self.planner.startswith("ompl-")


def _mh(planner: str, label: str, group: str = "paper") -> Method:
    return Method(planner=planner, group=group, label=label, uses_nfe=True)


METHODS: dict[str, Method] = {
    "msf-mtpo": Method(planner="msf-mtpo", label="MSF-MTPO"),
    "astar": Method(planner="astar", label="A*"),
    "astar-improved": Method(planner="astar-improved", label="improved A*"),
    "rrt-improved": Method(planner="rrt-improved", label="improved RRT", samples_from_nfe=True),
    "pso-improved": _mh("pso-improved", "improved PSO (SPSO)"),
    "icssa": _mh("icssa", "ICSSA"),
    "ba": _mh("ba", "BA"),
    "iwoa": _mh("iwoa", "IWOA"),
    "misao": _mh("misao", "MISAO"),
    "rrt-improved-los": Method(
        planner="rrt-improved-los", group="variant", label="improved RRT + shortcut", samples_from_nfe=True
    ),
    "pso": _mh("pso", "PSO", group="variant"),
    "theta-star": Method(planner="theta-star", group="peer", label="Theta*"),
    "lazy-theta-star": Method(planner="lazy-theta-star", group="peer", label="Lazy Theta*"),
    "cma-es": _mh("cma-es", "CMA-ES", group="peer"),
    "ompl-rrt-star-1s": Method(planner="ompl-rrt-star-1s", group="peer", label="RRT* 1 s"),
    "ompl-informedrrt-star-1s": Method(planner="ompl-informedrrt-star-1s", group="peer", label="Informed RRT* 1 s"),
    "ompl-bit-star-1s": Method(planner="ompl-bit-star-1s", group="peer", label="BIT* 1 s"),
    "ompl-rrt-star-10s": Method(planner="ompl-rrt-star-10s", group="peer", label="RRT* 10 s", max_seeds=5),
    "ompl-informedrrt-star-10s": Method(
        planner="ompl-informedrrt-star-10s", group="peer", label="Informed RRT* 10 s", max_seeds=5
    ),
    "ompl-bit-star-10s": Method(planner="ompl-bit-star-10s", group="peer", label="BIT* 10 s", max_seeds=5),
    "astar-dp-smooth": Method(
        planner="msf-mtpo", params={"bidirectional": False}, group="ablation", label="A* + DP + smoothing"
    ),
    "msf-mtpo-98": Method(
        planner="msf-mtpo", params={"neighbourhood": 98}, group="ablation", label="MSF-MTPO 98 moves"
    ),
    "astar-greedy": Method(planner="astar-greedy", group="ablation", label="A* + greedy pruning"),
}

PAPER_SET = tuple(name for name, m in METHODS.items() if m.group == "paper")
"""The paper's compared set, over which eq. 42's "paper-9" J is normalised."""


def methods_available() -> dict[str, Method]:
    """The methods whose planner is registered or whose peer library is installed."""
    peers = available_peers()
    return {name: m for name, m in METHODS.items() if m.planner in PLANNERS or m.planner in peers}


def run_method(scenario: Scenario, method: Method, seed: int, nfe: int) -> PlanResult:
    """Plan once with the method (its seed and budget where it takes them)."""
    params = dict(method.params)
    if method.stochastic:
        params["seed"] = seed
    if method.uses_nfe:
        params["nfe"] = nfe
    if method.samples_from_nfe:
        params["samples"] = nfe
    if method.planner in PLANNERS:
        return plan(scenario, method.planner, **params)
    peer: Baseline = available_peers()[method.planner]
    return plan_baseline(scenario, method.planner, peer, **params)
