"""``summary.md`` of a comparison: Table 4/5-like tables per map, the paper's reduction sentence reproduced from
our numbers beside its own, the statistics, and which of the paper's claims hold here."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

from msf_gcs.compare.methods import METHODS, PAPER_SET
from msf_gcs.compare.stats import (
    friedman_ranks,
    holm,
    paper_j,
    reductions,
    representative,
    summarise,
    wilcoxon_vs,
)

__all__ = ["PAPER_REDUCTIONS", "analyse", "glance_table", "summary_markdown"]

PAPER_REDUCTIONS = {
    "astar": (92.53, 10.72),
    "astar-improved": (91.14, 6.89),
    "rrt-improved": (96.76, 35.60),
    "pso-improved": (82.96, 2.23),
    "icssa": (86.92, 8.69),
    "ba": (67.33, 4.50),
    "iwoa": (90.02, 4.60),
    "misao": (90.93, 5.42),
}
"""The paper's Sec. 7 sentence: MSF-MTPO's reduction (%) of turning points and of length against each baseline."""

REFERENCE = "msf-mtpo"
_TESTED = ("length_m", "turning_points", "tp5", "total_turn_deg")

Row = Mapping[str, Any]


def analyse(rows: Sequence[Row], maps: Sequence[str], methods: Sequence[str]) -> dict[str, Any]:
    """Everything the summary and the figures need, from the rows alone."""
    by: dict[tuple[str, str], list[Row]] = defaultdict(list)
    for r in rows:
        by[r["map"], r["method"]].append(r)
    summary = {(k, m): summarise(by[k, m]) for k in maps for m in methods if by[k, m]}
    reps = {(k, m): representative(by[k, m]) for k in maps for m in methods}
    paper = [m for m in methods if m in PAPER_SET]
    j_paper: dict[tuple[str, str], float | None] = {}
    j_all: dict[tuple[str, str], float | None] = {}
    for k in maps:
        for m, j in paper_j({m: reps[k, m] for m in paper}).items():
            j_paper[k, m] = j
        for m, j in paper_j({m: reps[k, m] for m in methods}).items():
            j_all[k, m] = j
    tests = _wilcoxon(by, summary, maps, methods)
    return {"by": by, "summary": summary, "reps": reps, "j_paper": j_paper, "j_all": j_all, "tests": tests,
            "maps": list(maps), "methods": list(methods), "paper": paper}  # fmt: skip


def _median(summary: Mapping[tuple[str, str], Any], k: str, m: str, key: str) -> float | None:
    s = summary.get((k, m))
    return None if s is None or s[key] is None else float(s[key]["median"])


def _wilcoxon(by: Any, summary: Any, maps: Sequence[str], methods: Sequence[str]) -> dict[tuple[str, str, str], Any]:
    """Per map: each stochastic method against MSF-MTPO's value, Holm-corrected over methods x metrics."""
    out: dict[tuple[str, str, str], Any] = {}
    for k in maps:
        raw: list[tuple[str, str, float]] = []
        for m in methods:
            if m == REFERENCE or not METHODS[m].stochastic:
                continue
            for key in _TESTED:
                ref = _median(summary, k, REFERENCE, key)
                p = None if ref is None else wilcoxon_vs(by[k, m], ref, key)
                if p is not None:
                    raw.append((m, key, p))
        for (m, key, p), adj in zip(raw, holm([p for _, _, p in raw]), strict=True):
            out[k, m, key] = {"p": p, "p_holm": adj}
    return out


def _fmt(value: float | None, digits: int = 2, unit: str = "") -> str:
    return "n/a" if value is None else f"{value:.{digits}f}{unit}"


def _cell(s: Mapping[str, Any] | None, key: str, digits: int = 2) -> str:
    if s is None or s.get(key) is None:
        return "n/a"
    v = s[key]
    return f"{v['median']:.{digits}f} [{v['iqr']:.{digits}f}]" if v["iqr"] > 0 else f"{v['median']:.{digits}f}"


def _map_table(a: Mapping[str, Any], k: str) -> list[str]:
    head = ("| method | group | success (95 % CI) | length m (J1) | TP | TP>5° | TP>15° | turn ° (J3) | height std m "
            "(J2) | J4 1/m | J paper-9 | J all | time ms | work |")  # fmt: skip
    lines = [head, "|" + "---|" * 14]
    for m in a["methods"]:
        s = a["summary"].get((k, m))
        if s is None:
            continue
        rep = a["reps"][k, m]
        lo, hi = s["success_ci"]
        tp15 = "n/a" if rep is None else str(rep["tp15"])
        lines.append(
            f"| {METHODS[m].label} | {METHODS[m].group} | {s['successes']}/{s['runs']} ({lo:.2f}-{hi:.2f}) | "
            f"{_cell(s, 'length_m')} | {_cell(s, 'turning_points', 1)} | {_cell(s, 'tp5', 1)} | {tp15} | "
            f"{_cell(s, 'total_turn_deg', 0)} | {_cell(s, 'height_std_m')} | {_cell(s, 'safety_cost')} | "
            f"{_fmt(a['j_paper'].get((k, m)), 4)} | {_fmt(a['j_all'].get((k, m)), 4)} | {_cell(s, 'time_ms', 1)} | "
            f"{_work(a, k, m)} |"
        )
    return lines


def _work(a: Mapping[str, Any], k: str, m: str) -> str:
    rows = a["by"][k, m]
    works = sorted(r["work"] for r in rows)
    return str(works[(len(works) - 1) // 2]) if works else "n/a"


def _reduction_rows(a: Mapping[str, Any]) -> tuple[list[str], dict[str, dict[str, Any]]]:
    ours_tp = {k: v for k in a["maps"] if (v := _median(a["summary"], k, REFERENCE, "turning_points")) is not None}
    ours_len = {k: v for k in a["maps"] if (v := _median(a["summary"], k, REFERENCE, "length_m")) is not None}
    lines = [
        "| baseline | maps | TP reduction: ours, mean / of sums | paper | length reduction: ours, mean / of sums "
        "| paper |",
        "|---|---|---|---|---|---|",
    ]
    result: dict[str, dict[str, Any]] = {}
    for m, (paper_tp, paper_len) in PAPER_REDUCTIONS.items():
        if m not in a["methods"]:
            continue
        tp = reductions(ours_tp, {k: _median(a["summary"], k, m, "turning_points") for k in a["maps"]})
        ln = reductions(ours_len, {k: _median(a["summary"], k, m, "length_m") for k in a["maps"]})
        result[m] = {"tp": tp, "length": ln, "paper": (paper_tp, paper_len)}
        lines.append(
            f"| {METHODS[m].label} | {tp['maps']} | {_fmt(tp['mean_pct'], 1, ' %')} / {_fmt(tp['sum_pct'], 1, ' %')} | "
            f"{paper_tp:.2f} % | {_fmt(ln['mean_pct'], 1, ' %')} / {_fmt(ln['sum_pct'], 1, ' %')} | {paper_len:.2f} % |"
        )
    return lines, result


def _claims(a: Mapping[str, Any], red: Mapping[str, Mapping[str, Any]]) -> list[str]:
    maps, summary = a["maps"], a["summary"]
    out = []
    fewer = [m for m, r in red.items() if r["tp"]["mean_pct"] is not None and r["tp"]["mean_pct"] > 0]
    big = [m for m, r in red.items() if r["tp"]["mean_pct"] is not None and r["tp"]["mean_pct"] >= 67.33]
    shorter = [m for m, r in red.items() if r["length"]["mean_pct"] is not None and r["length"]["mean_pct"] > 0]
    big_len = [m for m, r in red.items() if r["length"]["mean_pct"] is not None and r["length"]["mean_pct"] >= 2.23]
    measured = [m for m, r in red.items() if r["tp"]["maps"] > 0]
    missing = [METHODS[m].label for m, r in red.items() if r["tp"]["maps"] == 0]
    note = f" ({', '.join(missing)}: no successful run on any map, not counted)" if missing else ""

    def verdict(ok: bool) -> str:
        return "**holds**" if ok else "**does not hold**"

    out.append(f"- Fewer turning points than every baseline: {verdict(len(fewer) == len(measured))} "
               f"({len(fewer)} of {len(measured)}){note}.")  # fmt: skip
    out.append(f"- By 67-97 % (at least 67.33 % against each): {verdict(len(big) == len(measured))} "
               f"({len(big)} of {len(measured)}).")  # fmt: skip
    out.append(f"- Shorter than every baseline: {verdict(len(shorter) == len(measured))} "
               f"({len(shorter)} of {len(measured)}).")  # fmt: skip
    out.append(f"- By 2.2-35.6 % (at least 2.23 % against each): {verdict(len(big_len) == len(measured))} "
               f"({len(big_len)} of {len(measured)}).")  # fmt: skip
    fewest = shortest = lowest_j = 0
    for k in maps:
        vals = {m: _median(summary, k, m, "turning_points") for m in a["paper"]}
        lens = {m: _median(summary, k, m, "length_m") for m in a["paper"]}
        js = {m: a["j_paper"].get((k, m)) for m in a["paper"]}
        fewest += _is_min(vals, REFERENCE)
        shortest += _is_min(lens, REFERENCE)
        lowest_j += _is_min(js, REFERENCE)
    n = len(maps)
    out.append(f"- Fewest turning points among the paper's nine on at least 5 of 6 maps: "
               f"{verdict(fewest >= (5 * n + 5) // 6)} ({fewest} of {n} maps).")  # fmt: skip
    out.append(f"- Shortest among the paper's nine on at least 5 of 6 maps: {verdict(shortest >= (5 * n + 5) // 6)} "
               f"({shortest} of {n} maps).")  # fmt: skip
    out.append(f'- Lowest paper-9 cost J "in most scenarios": {verdict(lowest_j > n / 2)} ({lowest_j} of {n} maps).')
    out.extend(_speed_claim(a))
    out.extend(_theta_claim(a))
    return out


def _is_min(values: Mapping[str, float | None], name: str) -> int:
    ours = values.get(name)
    others = [v for m, v in values.items() if m != name and v is not None]
    return int(ours is not None and all(ours <= v + 1e-9 for v in others))


def _speed_claim(a: Mapping[str, Any]) -> list[str]:
    """MSF-MTPO is the fastest of the methods that reach its length (within 1 %)."""
    wins, counted = 0, 0
    slower: set[str] = set()
    for k in a["maps"]:
        ours = _median(a["summary"], k, REFERENCE, "length_m")
        t_ours = _median(a["summary"], k, REFERENCE, "time_ms")
        if ours is None or t_ours is None:
            continue
        rivals = [m for m in a["methods"] if m != REFERENCE and (v := _median(a["summary"], k, m, "length_m"))
                  is not None and v <= 1.01 * ours and METHODS[m].group != "ablation"]  # fmt: skip
        counted += 1
        faster = [m for m in rivals if (_median(a["summary"], k, m, "time_ms") or 0) < t_ours]
        slower.update(METHODS[m].label for m in faster)
        wins += not faster
    text = "- Fastest of the methods (ablations aside) whose median length is within 1 % of MSF-MTPO's: "
    text += f"{'**holds**' if wins == counted else '**does not hold**'} ({wins} of {counted} maps"
    return [text + (f"; faster on some map: {', '.join(sorted(slower))})." if slower else ").")]


def _theta_claim(a: Mapping[str, Any]) -> list[str]:
    if "theta-star" not in a["methods"]:
        return []
    diffs = []
    for k in a["maps"]:
        ours, theirs = (
            _median(a["summary"], k, REFERENCE, "length_m"),
            _median(a["summary"], k, "theta-star", "length_m"),
        )
        if ours is not None and theirs is not None:
            diffs.append(100 * (ours - theirs) / theirs)
    if not diffs:
        return []
    text = ", ".join(f"{d:+.1f} %" for d in diffs)
    return [f"- (peer, not a paper claim) MSF-MTPO's length against Theta*, per map: {text}."]


def _tests_table(a: Mapping[str, Any]) -> list[str]:
    lines = ["| map | method | " + " | ".join(f"{k}: median vs ours, p (Holm)" for k in _TESTED) + " |",
             "|" + "---|" * (2 + len(_TESTED))]  # fmt: skip
    for k in a["maps"]:
        for m in a["methods"]:
            cells = []
            for key in _TESTED:
                t = a["tests"].get((k, m, key))
                mine, ref = _median(a["summary"], k, m, key), _median(a["summary"], k, REFERENCE, key)
                if t is None or mine is None or ref is None:
                    cells.append("n/a")
                else:
                    star = " *" if t["p_holm"] < 0.05 else ""
                    cells.append(f"{mine:.2f} vs {ref:.2f}, {t['p_holm']:.2g}{star}")
            if any(c != "n/a" for c in cells):
                lines.append(f"| {k} | {METHODS[m].label} | " + " | ".join(cells) + " |")
    return lines


def _ranks(a: Mapping[str, Any]) -> list[str]:
    lines = ["| metric | average rank over maps (1 = best) | Friedman p | left out (no value on some map) |",
             "|---|---|---|---|"]  # fmt: skip
    for key, label, source in (("length_m", "length", None), ("turning_points", "turning points", None),
                               ("j", "J paper-9", "j_paper")):  # fmt: skip
        table: dict[str, dict[str, float | None]] = {}
        for k in a["maps"]:
            names = a["paper"] if source else a["methods"]
            table[k] = {m: (a[source].get((k, m)) if source else _median(a["summary"], k, m, key)) for m in names}
        ranks, p, left = friedman_ranks(table)
        order = ", ".join(f"{METHODS[m].label} {r:.1f}" for m, r in sorted(ranks.items(), key=lambda x: x[1]))
        lines.append(f"| {label} | {order or 'n/a'} | {_fmt(p, 3) if p is None else f'{p:.2g}'} | "
                     f"{', '.join(METHODS[m].label for m in left) or '-'} |")  # fmt: skip
    return lines


def glance_table(a: Mapping[str, Any]) -> list[str]:
    """One row per method: successes over all maps, then per map the median length (m) / turning points of the
    successful runs (— where none succeeded), and the median time over all maps' runs."""
    maps = a["maps"]
    lines = ["| method | success | " + " | ".join(maps) + " | median time ms |", "|" + "---|" * (len(maps) + 3)]
    for m in a["methods"]:
        runs = [r for k in maps for r in a["by"][k, m]]
        if not runs:
            continue
        ok = sum(1 for r in runs if r["success"])
        cells = []
        for k in maps:
            length, tp = _median(a["summary"], k, m, "length_m"), _median(a["summary"], k, m, "turning_points")
            cells.append("—" if length is None or tp is None else f"{length:.1f} / {tp:g}")
        times = sorted(r["time_ms"] for r in runs)
        lines.append(
            f"| {METHODS[m].label} | {ok}/{len(runs)} | " + " | ".join(cells) + f" | {times[len(times) // 2]:.0f} |"
        )
    return lines


def summary_markdown(a: Mapping[str, Any], header: Mapping[str, Any]) -> str:
    """The whole ``summary.md``."""
    red_lines, red = _reduction_rows(a)
    paper_names = ", ".join(METHODS[m].label for m in a["paper"])
    lines = [
        "# MSF-MTPO against the paper's baselines and peers",
        "",
        f"Command: `{header['command']}`",
        "",
        f"{header['runs']} runs on {len(a['maps'])} maps, {len(a['methods'])} methods, {header['seeds']} seeds "
        f"per stochastic method, {header['nfe']} evaluations per optimiser run; {header['machine']}; "
        f"wall time {header['wall_s']:.0f} s (this invocation); the runs' CPU time sums to {header['cpu_s']:.0f} s.",
        "",
        "How to read: *success* is exact feasibility (the pipeline's end check: bounds, clearance against the true "
        "shapes, pitch, turn limit), with its Wilson 95 % interval; quality columns are medians [IQR] over the "
        "successful runs only (n/a: none succeeded). *TP* counts the turning points of the waypoint polyline (the "
        "project's rule; MSF-MTPO's corners before smoothing), *TP>5°* and *TP>15°* those of the flown path above "
        "5 and 15 deg (TP>15° of the representative run). J is the paper's eq. 42-43 cost (weights 0.25) of each "
        "method's median-length successful run, normalised over a named set: *paper-9* = "
        f"{paper_names}; *all* = every method in the table. Adding methods to the set rescales every column, so "
        "the two J columns can rank differently. Deterministic methods run once per map (time: median of 3); "
        "OMPL's time-bounded planners are not reproducible from a seed.",
        "",
    ]
    lines += ["## At a glance", "", "Median length (m) / turning points of the successful runs per map.", "",
              *glance_table(a), ""]  # fmt: skip
    for k in a["maps"]:
        lines += [f"## {k}", "", *_map_table(a, k), ""]
    lines += ["## The paper's reduction sentence, from our numbers", "",
              "MSF-MTPO's reduction of turning points (TP) and length against each baseline: the mean of the "
              "per-map reductions and the reduction of the sums, over the maps where the baseline has a "
              "successful run, beside the paper's figures.", "", *red_lines, ""]  # fmt: skip
    lines += ["## Which of the paper's claims hold here", "", *_claims(a, red), ""]
    lines += ["## Wilcoxon signed-rank tests against MSF-MTPO", "",
              "Two-sided one-sample tests of each stochastic method's successful runs against MSF-MTPO's "
              "(deterministic) value, Holm-corrected over methods x metrics within each map; * p < 0.05; "
              "n/a: fewer than 5 successful runs.", "", *_tests_table(a), ""]  # fmt: skip
    lines += ["## Ranks across maps", "", *_ranks(a), ""]
    return "\n".join(lines) + "\n"
