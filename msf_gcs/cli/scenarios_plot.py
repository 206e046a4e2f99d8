"""``msf-gcs scenarios plot EPISODE.json --out PNG [--certificate]``: draw one generated episode: the static map
from above, the nominal path, the movers' tracks, and the distance to the nearest mover over time."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from msf_gcs.cli.common import fail, read_scenario

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("plot", help="draw one episode of a suite (map, nominal path, mover tracks)")
    parser.add_argument("episode", help="an episode file (msf-gcs scenarios generate)")
    parser.add_argument("--out", required=True, metavar="PNG", help="picture to write")
    parser.add_argument("--depart", type=float, default=None, help="departure time, s (default: the suite's)")
    parser.add_argument("--certificate", action="store_true", help="also search and draw the certificate")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from msf_gcs.suite.episode import DEPART_S, TIME_LIMIT_FACTOR
    from msf_gcs.suite.placement import Nominal
    from msf_gcs.suite.plot import plot_episode
    from planners import PlanStatus, plan
    from planners.spacetime import SpaceTimeParams, certify

    scenario = read_scenario(args.episode)
    if scenario is None:
        return 2
    depart = DEPART_S if args.depart is None else args.depart
    if not (np.isfinite(depart) and depart >= 0.0):
        fail(f"--depart: must be a time >= 0, got {args.depart}")
        return 2
    result = plan(scenario)
    if result.status is not PlanStatus.EXACT:
        fail(f"{args.episode}: no exact plan of the static world ({result.status.value})")
        return 3
    nominal = Nominal(
        path_enu_m=np.asarray(result.path_enu_m), speed_mps=scenario.vehicle.cruise_speed_mps, depart_s=depart
    )
    certificate = None
    if args.certificate:
        params = SpaceTimeParams(time_limit_s=TIME_LIMIT_FACTOR * nominal.duration_s)
        certificate = certify(scenario, depart_s=depart, params=params)
        print(f"certificate: {certificate.status.value} in {certificate.expansions} expansions")
    try:
        plot_episode(scenario, nominal, certificate, args.out)
    except OSError as error:
        fail(f"--out: cannot write {args.out!r}: {error.strerror or error}")
        return 2
    print(f"wrote {args.out}")
    return 0
