"""Look inside one episode of a suite flown by ``apf`` (run manually): what the avoider saw and did in the seconds
before a collision (or its least dynamic clearance), beside the truth.

    .venv/bin/python -m benchmarks.erratic_probe --scenarios /work/gen/suite-2026 --episode 177 [--before 3]

Prints, every control tick of the last ``--before`` seconds: the avoider's mode, the vehicle's speed, the commanded
velocity, whether the shield stepped in, and for the nearest true mover its true surface gap, the gap the avoider's
prediction of it had (its track extrapolated to now), the track's report age and the prediction's position error.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

import msf_gcs.avoidbench.episode as episode_module
from planners import ApfParams


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--scenarios", type=Path, required=True)
    parser.add_argument("--episode", type=int, required=True)
    parser.add_argument("--before", type=float, default=3.0)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    manifest = json.loads((args.scenarios / "manifest.json").read_text())
    entry = next(e for e in manifest["episodes"] if e["index"] == args.episode)
    overrides: dict[str, Any] = {}
    for item in args.set:
        name, text = item.split("=", 1)
        default = getattr(ApfParams(), name)
        overrides[name] = type(default)(float(text)) if not isinstance(default, bool) else text in ("1", "true")
    ticks: list[dict[str, Any]] = []
    make = episode_module.make_avoider
    import planners.apf as apf_module

    choices: list[Any] = []
    real_shield = apf_module.shield

    def spy(*a: Any, **k: Any) -> Any:
        choice = real_shield(*a, **k)
        choices.append((a[2], choice, a[4].shape[0]))
        return choice

    apf_module.shield = spy  # type: ignore[assignment]

    def recording(*a: Any, **k: Any) -> Any:
        avoider = make(*a, **k)
        inner = avoider.step

        def step(own: Any, tracks: Any, t_s: float) -> Any:
            before = avoider.state.shield_interventions  # type: ignore[attr-defined]
            choices.clear()
            out = inner(own, tracks, t_s)
            after = avoider.state.shield_interventions  # type: ignore[attr-defined]
            ticks.append(
                {
                    "t": t_s,
                    "mode": out.mode.value,
                    "pos": np.asarray(own.pos_enu_m).copy(),
                    "vel": np.asarray(own.vel_enu_mps).copy(),
                    "cmd": np.asarray(out.command.vel_enu_mps).copy(),
                    "shield": after > before,
                    "ids": tracks.ids,
                    "tpos": tracks.pos_enu_m.copy(),
                    "tvel": tracks.vel_enu_mps.copy(),
                    "tt": tracks.t_s.copy(),
                    "events": [f"{e.kind} {e.detail}" for e in out.events],
                    "choice": choices[-1] if choices else None,
                }
            )
            return out

        avoider.step = step  # type: ignore[method-assign]
        return avoider

    episode_module.make_avoider = recording  # type: ignore[assignment]
    params = ApfParams(**overrides) if overrides else None
    run = episode_module.run_episode(args.scenarios, entry, manifest, "apf", keep=True, params=params)
    row, truth = run.row, run.truth
    assert truth is not None
    print(
        f"outcome {row['outcome']} at {row['collided_at_s']} s, min dyn clearance {row['min_clearance_dyn_m']},"
        f" replans {row['replans']}, shield {row['shield']}"
    )
    t_truth = np.asarray(truth.t)
    dyn = np.asarray(truth.dyn)
    end = row["collided_at_s"] if row["collided_at_s"] is not None else float(t_truth[int(np.argmin(dyn))])
    ids = truth.ids
    for tick in ticks:
        if not (end - args.before <= tick["t"] <= end + 0.05):
            continue
        k = round(tick["t"] * 100.0)
        centres = truth.centres[min(k, len(truth.centres) - 1)]
        gaps = np.linalg.norm(centres - tick["pos"], axis=1) - truth.radii - 0.3
        j = int(np.argmin(gaps))
        line = (
            f"t {tick['t']:6.2f} {tick['mode']:6s} |v| {np.linalg.norm(tick['vel']):4.2f}"
            f" cmd {np.round(tick['cmd'], 2)} {'S' if tick['shield'] else ' '} near {ids[j]} gap {gaps[j]:5.2f}"
        )
        if ids[j] in tick["ids"]:
            i = tick["ids"].index(ids[j])
            age = tick["t"] - tick["tt"][i]
            pred = tick["tpos"][i] + tick["tvel"][i] * age
            err = float(np.linalg.norm(pred - centres[j]))
            pgap = float(np.linalg.norm(pred - tick["pos"]) - truth.radii[j] - 0.3)
            true_v = (truth.centres[min(k + 1, len(truth.centres) - 1)][j] - centres[j]) * 100.0
            rel = tick["pos"] - centres[j]
            closing = -float(np.dot(rel, tick["vel"] - true_v)) / max(float(np.linalg.norm(rel)), 1e-9)
            line += f" pgap {pgap:5.2f} age {age:4.2f} err {err:4.2f} close {closing:4.2f}"
            line += f" tv {np.round(true_v[:2], 1)} rv {np.round(tick['tvel'][i][:2], 1)}"
        else:
            line += " (no track)"
        if tick["choice"] is not None and tick["shield"]:
            want, choice, n_near = tick["choice"]
            m = choice.margins
            ok_dyn = int(np.sum(m[:, 1] >= 0.0))
            ok_both = int(np.sum((m[:, 0] >= 0.0) & (m[:, 1] >= 0.0)))
            line += (
                f" | want {np.round(want, 1)} k {choice.index} m {np.round(m[choice.index], 2)}"
                f" dyn-ok {ok_dyn}/{len(m)} both-ok {ok_both} near {n_near} best-dyn {np.nanmax(m[:, 1]):.2f}"
            )
        if tick["events"]:
            line += " " + ";".join(tick["events"])
        print(line)
    return 0 if not math.isnan(end) else 1


if __name__ == "__main__":
    raise SystemExit(main())
