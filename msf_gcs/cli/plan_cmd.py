"""``msf-gcs plan SCENARIO``: plan a path, print a summary, write the plan file and a picture.

Exit 0 on an exact plan; 2 on invalid input, including a lattice over ``--max-lattice-nodes`` (one line naming
the field); 3 when no flyable plan came out (``no_path``, ``budget_exhausted`` after ``--budget-s``, ...).
"""

from __future__ import annotations

import argparse
from typing import Any

from msf_gcs.cli.common import fail, read_scenario
from msf_gcs.plan_file import plan_to_dict, write_plan
from planners import PIPELINES, PLANNERS, PlanResult, PlanStatus, plan
from planners.admission import LatticeLimits

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("plan", help="plan a flyable 3D path for a scenario")
    parser.add_argument("scenario", help="msf-scenario/1 JSON file")
    parser.add_argument("--planner", default="msf-mtpo", choices=sorted(PLANNERS), help="registered planner")
    parser.add_argument("--neighbourhood", type=int, choices=(26, 98), help="grid moves (default: the planner's)")
    parser.add_argument("--prune", choices=("dp", "greedy", "none"), help="inflection-point correction rule")
    parser.add_argument("--no-smooth", action="store_true", help="skip tangent-circle smoothing")
    parser.add_argument(
        "--budget-s",
        type=_positive,
        default=DEFAULT_BUDGET_S,
        metavar="S",
        help=f"wall-clock budget of the plan; longer ends budget_exhausted (default {DEFAULT_BUDGET_S:g})",
    )
    parser.add_argument(
        "--max-lattice-nodes",
        type=int,
        default=LatticeLimits().max_nodes,
        metavar="N",
        help="largest planning lattice in nodes (default %(default)s)",
    )
    parser.add_argument(
        "--max-lattice-bytes",
        type=int,
        default=LatticeLimits().max_bytes,
        metavar="B",
        help="largest estimated lattice memory in bytes (default %(default)s)",
    )
    parser.add_argument("--out", metavar="PLAN.json", help="write the msf-plan/1 file here")
    parser.add_argument("--plot", metavar="PLAN.png", help="draw the obstacles and the path stages here")
    parser.set_defaults(handler=run)


DEFAULT_BUDGET_S = 120.0


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not 0.0 < value <= 1e6:
        raise argparse.ArgumentTypeError(f"must be in (0, 1e6] seconds, got {text!r}")
    return value


def _limits(args: argparse.Namespace) -> dict[str, Any]:
    """Budget and lattice limits: how this run plans, not part of the plan (so not in the plan file's params)."""
    return {
        "budget_s": args.budget_s,
        "max_lattice_nodes": args.max_lattice_nodes,
        "max_lattice_bytes": args.max_lattice_bytes,
    }


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    params: dict[str, Any] = {}
    if args.neighbourhood is not None:
        params["neighbourhood"] = args.neighbourhood
    if args.prune is not None:
        params["prune"] = args.prune
    if args.no_smooth:
        params["smooth"] = False
    return params


def _summary(path: str, result: PlanResult) -> str:
    t = result.timing_ms["total"]
    if result.metrics is None:
        return f"{path}: {result.planner}: {result.status.value} after {result.expansions} expansions in {t:.1f} ms"
    m = result.metrics
    text = (
        f"{path}: {result.planner}: {result.status.value}: length {m.length_m:.2f} m, "
        f"{m.turning_points} turning points, total turn {m.total_turn_deg:.1f} deg, "
        f"clearance {m.min_clearance_m:.3f} m, {len(result.path_enu_m)} points, "
        f"{result.expansions} expansions, {t:.1f} ms"
    )
    for problem in result.violations:
        text += f"\n  warning: {problem}"
    return text


def run(args: argparse.Namespace) -> int:
    scenario = read_scenario(args.scenario)
    if scenario is None:
        return 2
    params = _overrides(args)
    try:
        limits = _limits(args) if args.planner in PIPELINES else {}
        result = plan(scenario, args.planner, **params, **limits)
    except ValueError as error:
        fail(str(error))
        return 2
    print(_summary(args.scenario, result))
    if args.out:
        try:
            write_plan(args.out, plan_to_dict(result, scenario, params))
        except OSError as error:
            fail(f"--out: cannot write {args.out!r}: {error.strerror or error}")
            return 2
    if args.plot:
        from msf_gcs.plotting import plot_plan

        try:
            plot_plan(scenario, result.stages, args.plot, title=f"{scenario.name}: {result.planner}")
        except OSError as error:
            fail(f"--plot: cannot write {args.plot!r}: {error.strerror or error}")
            return 2
    return 0 if result.status is PlanStatus.EXACT else 3
