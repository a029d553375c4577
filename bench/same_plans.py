"""Plan benchmark cases with ``--reproducible`` semantics and write each plan, to diff two commits' plans.

    PYTHONPATH=<tree> python bench/same_plans.py OUT_DIR [--cases SP_arch,...|quick] [--heuristics stiffplan,z]

Cases come from bench/cases (or $BARCLI_SHARED_CASES, or ``--cases-dir``). Each plan goes to
OUT_DIR/<case>.<heuristic>.json (wall-clock statistics zeroed, as ``barcli plan --reproducible``
does) and one line per plan prints its status and planning time.
Run it with PYTHONPATH set to an old worktree and to the new one, then ``diff -r`` the two dirs
(before 4dc9dbb ``cell_sha256`` hashed the checkout's absolute robot file paths and so differed).
Before the RRT effort became an iteration count only, a wall-clock safety stop made plans differ
from run to run on a loaded machine; compare old commits on an idle one.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from barcli import api
from barcli.importers.benchmark import default_cases_dir, load_case
from barcli.model import PlanRequest, dumps_document
from barcli.robot import load_cell

from _cases import need_cases  # bench/_cases.py

QUICK = "1_exp_tets,four-frame,simple_frame,IA_Arch_subset_4_tets,topopt-101_tiny"
FULL = "SP_arch,IT_arch,SP_column,topopt_vault_tiny_S10,topopt-101_tiny,IA_Arch_subset_4_tets,1_exp_tets," \
       "four-frame,simple_frame"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--cases", default=FULL, help=f"comma-separated, or 'quick' ({QUICK})")
    ap.add_argument("--heuristics", default="stiffplan,z")
    ap.add_argument("--time-limit", type=float, default=600.0)
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir(),
                    help="folder holding cases.json (default: $BARCLI_SHARED_CASES, else bench/cases)")
    args = ap.parse_args()
    names = (QUICK if args.cases == "quick" else args.cases).split(",")
    cases = need_cases(__file__, args.cases_dir, names)
    if cases is None:
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for name in names:
        case = load_case(args.cases_dir, name, cases)
        cell = load_cell(case.cell)
        for h in args.heuristics.split(","):
            req = PlanRequest(process=case.process, tolerance=case.tolerance, heuristic=h, seed=0,
                              time_limit=args.time_limit)
            t0 = time.perf_counter()
            plan = api.plan(case.network, cell, req, timed=True, design_name=name, cell_name=case.cell)
            wall = time.perf_counter() - t0
            plan.statistics.wall_time = 0.0
            plan.statistics.time_in = {k: 0.0 for k in plan.statistics.time_in}
            (args.out / f"{name}.{h}.json").write_text(dumps_document(plan))
            print(f"{name} {h} {plan.status} {wall:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
