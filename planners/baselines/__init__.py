"""Planners outside the MSF-MTPO pipeline: the paper's baselines (Sec. 7, Tables 4-5) and pure peers.

Each is registered in ``BASELINES`` (and so in ``planners.PLANNERS``) and runs through ``planners.plan`` like
every other planner: the pipeline builds the collision checker, the baseline returns a path
(``BaselinePath``), and the pipeline measures it and applies its end check, so an infeasible best path is
reported as ``PlanStatus.INFEASIBLE`` with its violations, never as exact. The specification behind each
(operators, parameters, and the choices made where a source is silent) is in its module's docstring and in the
comparison note (``shared/design/baselines.md``).
"""

from __future__ import annotations

from planners.baselines.astar_improved import IMPROVED_ASTAR
from planners.baselines.ba import BAParams, ba
from planners.baselines.common import Baseline, BaselinePath
from planners.baselines.icssa import ICSSAParams, icssa
from planners.baselines.iwoa import IWOAParams, iwoa
from planners.baselines.metaheuristic import metaheuristic_baseline
from planners.baselines.misao import MISAOParams, misao
from planners.baselines.pso import PSOParams, pso
from planners.baselines.rrt_improved import rrt_baseline
from planners.baselines.spso import SPSOParams
from planners.baselines.theta_star import theta_star_baseline

__all__ = ["BASELINES", "Baseline", "BaselinePath"]

BASELINES: dict[str, Baseline] = {
    "astar-improved": IMPROVED_ASTAR,
    "rrt-improved": rrt_baseline("rrt-improved", shortcut=False),
    "rrt-improved-los": rrt_baseline("rrt-improved-los", shortcut=True),
    "pso": metaheuristic_baseline("pso", "standard PSO (w 0.9 -> 0.4) on K free waypoints", pso, PSOParams),
    "pso-improved": metaheuristic_baseline(
        "pso-improved", "SPSO (Phung & Ha 2021) on its spherical leg chain", pso, SPSOParams, encoding="spherical"
    ),
    "icssa": metaheuristic_baseline("icssa", "ICSSA (He & Wang 2024), chaotic sparrow search", icssa, ICSSAParams),
    "ba": metaheuristic_baseline("ba", "bat algorithm (Yang 2010)", ba, BAParams),
    "iwoa": metaheuristic_baseline("iwoa", "IWOA (You et al. 2024), multi-strategy whale algorithm", iwoa, IWOAParams),
    "misao": metaheuristic_baseline("misao", "MISAO (Zhou et al. 2024), improved snow ablation", misao, MISAOParams),
    "theta-star": theta_star_baseline(lazy=False),
    "lazy-theta-star": theta_star_baseline(lazy=True),
}
