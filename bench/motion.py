"""Benchmark of the motion primitives: success rate and time of place / extrude per element, transit queries.

Scenes (cases from bench/cases, placed by ``barcli.importers.benchmark.load_case`` as cases.json says):
- assembly: the full Short Arch (SP_arch, 39 bars) in the paper's cell (abb_irb4600_40_255_track),
  each element planned against all the others built
  (the first step of the backward search, the most cluttered one);
- extrusion: an extrusion case (default topopt-101_tiny, 76 elements) in the desk IRB 120 extruder
  cell; each element against all others;
- transit: RRT-Connect queries between the end of one element's place (or extrusion) and the
  start of another's, random pairs (seeded), obstacles all other elements.

Run from the repository root: ``python bench/motion.py [--cases-dir bench/cases] [--pairs 20]``.
Prints one table; timings are wall-clock on this machine.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from barcli.importers.benchmark import default_cases_dir, load_case  # noqa: E402
from barcli.model import PlanRequest  # noqa: E402
from barcli.motion import MotionPlanner  # noqa: E402
from barcli.robot import load_cell  # noqa: E402

from _cases import need_cases  # noqa: E402  (bench/_cases.py)


def z_order(net) -> list[int]:
    """Elements by the height of their midpoint (a plausible bottom-up build order)."""
    return sorted(net.bar_ids, key=lambda e: (float(net.bar(e).axis.midpoint[2]), e))


def element_runs(mp: MotionPlanner, elements, full_motion: bool, below: bool = False):
    """Plan every element against all the others (``below``: against those before it in ``elements``)."""
    ok, times, reasons, plans = 0, [], Counter(), {}
    all_ids = frozenset(elements)
    for k, e in enumerate(elements):
        built = frozenset(elements[:k]) if below else all_ids - {e}
        t0 = time.perf_counter()
        ep = mp.plan_element(e, built, full_motion=full_motion)
        times.append(time.perf_counter() - t0)
        if ep is None:
            reasons[mp.failure_reason(e).split(" (")[0][:90]] += 1
        else:
            ok += 1
            plans[e] = ep
    return ok, times, reasons, plans


def transit_runs(mp: MotionPlanner, plans: dict, elements, n_pairs: int, seed: int):
    rng = np.random.default_rng(seed)
    ids = sorted(plans)
    ok, times, statuses = 0, [], Counter()
    all_ids = frozenset(elements)
    for _ in range(n_pairs if len(ids) >= 2 else 0):
        a, b = (int(x) for x in rng.choice(ids, size=2, replace=False))
        st: dict = {}
        t0 = time.perf_counter()
        path = mp.plan_transit(plans[a].end_conf, plans[b].start_conf, all_ids - {a, b}, stats=st)
        times.append(time.perf_counter() - t0)
        statuses[st.get("status", "?").split(" (")[0]] += 1
        ok += path is not None
    return ok, times, statuses


def row(label: str, ok: int, n: int, times: list[float]) -> str:
    if not times:
        return f"| {label} | 0/0 | - | - |"
    return (f"| {label} | {ok}/{n} ({100.0 * ok / n:.0f} %) | {1e3 * statistics.median(times):.0f} | "
            f"{1e3 * max(times):.0f} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir(), help="folder holding cases.json")
    ap.add_argument("--assembly", default="SP_arch")
    ap.add_argument("--extrusion", default="topopt-101_tiny")
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    cases = need_cases(__file__, args.cases_dir, (args.assembly, args.extrusion))
    if cases is None:
        return 2
    lines = ["| primitive | success | median (ms) | max (ms) |", "|---|---|---|---|"]
    notes = []

    case = load_case(args.cases_dir, args.assembly, cases)
    net, cell = case.network, load_cell(case.cell)
    with MotionPlanner(cell, net, PlanRequest(process="assembly"), seed=args.seed) as mp:
        ids = net.bar_ids
        ok, t, why, _ = element_runs(mp, ids, full_motion=False)
        lines.append(row(f"{args.assembly} place+pick, end poses only (--no-motion), all others built", ok, len(ids), t))
        with MotionPlanner(cell, net, PlanRequest(process="assembly"), kin=mp.kin, world=mp.world,
                           seed=args.seed) as mp2:
            ok, t, why, plans = element_runs(mp2, ids, full_motion=True)
            lines.append(row(f"{args.assembly} place+pick, full Cartesian paths, all others built", ok, len(ids), t))
            notes += [f"{args.assembly} place failures: {n} x {w}" for w, n in why.most_common(4)]
            ok_t, t_t, st = transit_runs(mp2, plans, ids, args.pairs, args.seed)
            lines.append(row(f"{args.assembly} transit between random element pairs", ok_t, len(t_t), t_t))
            notes.append(f"{args.assembly} transit outcomes: " + ", ".join(f"{k} {v}" for k, v in st.most_common()))
            notes.append(f"{args.assembly} statistics: {mp2.statistics()}")
        with MotionPlanner(cell, net, PlanRequest(process="assembly"), kin=mp.kin, world=mp.world,
                           seed=args.seed) as mp3:
            ok, t, why, _ = element_runs(mp3, z_order(net), full_motion=True, below=True)
            lines.append(row(f"{args.assembly} place+pick, full paths, only the bars below built (z order)",
                             ok, len(ids), t))
            notes += [f"{args.assembly} z-order place failures: {n} x {w}" for w, n in why.most_common(4)]

    case = load_case(args.cases_dir, args.extrusion, cases)
    net, cell = case.network, load_cell(case.cell)
    with MotionPlanner(cell, net, PlanRequest(process="extrusion", approach_distance=0.02, retreat_distance=0.02),
                       seed=args.seed) as mp:
        ids = net.bar_ids
        ok, t, why, plans = element_runs(mp, ids, full_motion=True)
        lines.append(row(f"{args.extrusion} extrude (IRB 120), full paths, all others built", ok, len(ids), t))
        notes += [f"{args.extrusion} extrude failures: {n} x {w}" for w, n in why.most_common(4)]
        ok_t, t_t, st = transit_runs(mp, plans, ids, args.pairs, args.seed)
        lines.append(row(f"{args.extrusion} transit between random element pairs", ok_t, len(t_t), t_t))
        notes.append(f"{args.extrusion} transit outcomes: " + ", ".join(f"{k} {v}" for k, v in st.most_common()))
        notes.append(f"{args.extrusion} statistics: {mp.statistics()}")
    with MotionPlanner(cell, net, PlanRequest(process="extrusion", approach_distance=0.02, retreat_distance=0.02),
                       seed=args.seed) as mp:
        ok, t, why, _ = element_runs(mp, z_order(net), full_motion=True, below=True)
        lines.append(row(f"{args.extrusion} extrude, full paths, only the elements below built (z order)",
                         ok, len(ids), t))
        notes += [f"{args.extrusion} z-order extrude failures: {n} x {w}" for w, n in why.most_common(4)]

    print("\n".join(lines))
    print()
    print("\n".join(notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
