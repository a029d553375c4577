"""Plan shared cases under the contact rule and re-check them: solved, time, min clearance (issue 13).

``python bench/contact.py [--cases SP_arch,IT_arch] [--heuristics stiffplan,z] [--clearance M] [--no-deformed]``
plans each case with motion (``api.plan``, the request defaults unless ``--clearance`` /
``--insertion-length`` / ``--contact-tolerance`` are given), runs ``barcli check``'s checker on the
plan and prints one Markdown row per case and heuristic: found, planning time, check time, the
smallest clearance ``check`` measured (and in which step and phase, between which bodies), and for
a case that cannot keep the clearance, the pairs of bars the design itself puts too close.
Figures depend on the machine's load: say it when quoting them.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from barcli import api
from barcli.export.check import check_plan
from barcli.importers.benchmark import default_cases_dir, load_case
from barcli.model import PlanRequest
from barcli.robot import load_cell

from _cases import need_cases  # bench/_cases.py


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="SP_arch,IT_arch,topopt-101_tiny", help="comma-separated case names")
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir(), help="folder holding cases.json")
    ap.add_argument("--heuristics", default="stiffplan,z")
    ap.add_argument("--time-limit", type=float, default=600.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--clearance", type=float, default=None, help="m (default: the request's, 0.001)")
    ap.add_argument("--insertion-length", type=float, default=None, help="m (default 0.01)")
    ap.add_argument("--contact-tolerance", type=float, default=None, help="m (default 0.00005)")
    ap.add_argument("--no-deformed", action="store_true", help="request deformed_collision false (the design poses)")
    args = ap.parse_args()
    names = args.cases.split(",")
    cases = need_cases(__file__, args.cases_dir, names)
    if cases is None:
        return 2
    rule = {k: v for k, v in (("clearance", args.clearance), ("insertion_length", args.insertion_length),
                              ("contact_tolerance", args.contact_tolerance)) if v is not None}
    print(f"load average at start: {os.getloadavg()[0]:.1f}", file=sys.stderr)
    print("| case | heuristic | rule | found | plan (s) | check (s) | sound | min clearance (mm), step, phase, bodies |")
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        case = load_case(args.cases_dir, name, cases)
        cell = load_cell(case.cell)
        for h in args.heuristics.split(","):
            extra = {"deformed_collision": False} if args.no_deformed else {}
            req = PlanRequest(process=case.process, tolerance=case.tolerance, heuristic=h, seed=args.seed,
                              time_limit=args.time_limit, **rule, **extra)
            t0 = time.perf_counter()
            plan = api.plan(case.network, cell, req, timed=True, design_name=name, cell_name=case.cell)
            wall = time.perf_counter() - t0
            label = (", ".join(f"{k} {v * 1000:g} mm" for k, v in rule.items()) or "defaults") + \
                (", design poses" if args.no_deformed else "")
            if plan.status != "solved":
                why = plan.report.reason if plan.report else plan.status
                bad = "; ".join(f"{e}: {w}" for e, w in list((plan.report.unplaceable_elements or {}).items())[:2])
                print(f"| {name} | {h} | {label} | no: {why} | {wall:.1f} | - | - | {bad} |", flush=True)
                continue
            t1 = time.perf_counter()
            rep = check_plan(plan, case.network, cell)
            chk = time.perf_counter() - t1
            low = "-"
            if rep.min_clearance is not None:
                row = next(c for c in rep.clearances if c["step"] == rep.min_clearance_step)
                low = (f"{rep.min_clearance * 1000:.3f}, step {rep.min_clearance_step + 1}, {row['phase']}, "
                       f"{' - '.join(row['bodies'])}")
            print(f"| {name} | {h} | {label} | yes | {wall:.1f} | {chk:.1f} | "
                  f"{'yes' if rep.ok else 'NO: ' + rep.problems[0].line()} | {low} |", flush=True)
    print(f"load average at end: {os.getloadavg()[0]:.1f}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
