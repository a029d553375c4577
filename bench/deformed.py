"""Deformed-structure collision on and off, side by side in one run: planning time, search effort, and the
per-step figures the plan records (largest fit-up gap, largest displacement of a built bar near the robot).

    python bench/deformed.py [--cases SP_arch,IT_arch] [--heuristics stiffplan,z] [--no-example] [--compensate]

Each configuration is planned twice in the same process, off then on (deformed_collision false / true;
with --compensate a third time, on and compensate_deflection),
with motion, seed 0, the case's tolerance; the wall time includes the stiffplan precomputation and the
transit/transfer planning and the near-robot measurement, not the time parameterisation. CPU time
(``time.process_time``) is printed beside it: on a shared machine it is the fairer comparison. The load
average is printed with every row.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from barcli import api
from barcli.importers.benchmark import default_cases_dir, load_case
from barcli.model import PlanRequest
from barcli.robot import load_cell

from _cases import need_cases  # bench/_cases.py

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tet_arch.json"
EXAMPLE_CELL = "abb_irb4600_40_255_track"


def row(name: str, network, cell, base: PlanRequest, cell_name: str, compensate: bool) -> str:
    out = []
    runs = [{"deformed_collision": False}, {"deformed_collision": True}]
    if compensate:
        runs.append({"deformed_collision": True, "compensate_deflection": True})
    for update in runs:
        req = base.model_copy(update=update)
        t0, c0 = time.perf_counter(), time.process_time()
        plan = api.plan(network, cell, req, timed=False, design_name=name, cell_name=cell_name)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        gap = max((s.fit_up_gap or 0.0) for s in plan.steps) if plan.steps else float("nan")
        near = max((s.max_displacement_near_robot or 0.0) for s in plan.steps) if plan.steps else float("nan")
        out.append((plan.status, wall, cpu, plan.statistics.states_expanded, plan.statistics.backtracks, gap, near))
    (s0, w0, c0, n0, b0, _, near0), (s1, w1, c1, n1, b1, g1, near1) = out[:2]
    comp = f"{out[2][0]}, {out[2][1]:.1f} s ({out[2][2]:.1f} s CPU)" if compensate else "-"
    return (f"| {name} | {base.heuristic} | {s0} / {s1} | {w0:.1f} / {w1:.1f} | {c0:.1f} / {c1:.1f} | {c1 / c0:.2f} | "
            f"{n0} / {n1} | {b0} / {b1} | {g1 * 1e3:.3f} | {near0 * 1e3:.3f} / {near1 * 1e3:.3f} | {comp} | "
            f"{os.getloadavg()[0]:.1f} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="SP_arch,IT_arch")
    ap.add_argument("--heuristics", default="stiffplan,z")
    ap.add_argument("--no-example", action="store_true", help="leave out the README example (examples/tet_arch.json)")
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir())
    ap.add_argument("--compensate", action="store_true", help="also plan with compensate_deflection (on)")
    args = ap.parse_args()
    names = [c for c in args.cases.split(",") if c]
    cases = need_cases(__file__, args.cases_dir, names)
    if cases is None:
        return 2
    print("| case | heuristic | status off / on | wall time off / on (s) | CPU time off / on (s) | on / off (CPU) | "
          "states off / on | "
          "backtracks off / on | max fit-up gap (mm) | max displacement near robot off / on (mm) | "
          "--compensate | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    if not args.no_example:
        print(row("tet_arch (README example)", api.load_design(EXAMPLE), load_cell(EXAMPLE_CELL),
                  PlanRequest(), EXAMPLE_CELL, args.compensate), flush=True)
    for name in names:
        case = load_case(args.cases_dir, name, cases)
        cell = load_cell(case.cell)
        for h in args.heuristics.split(","):
            base = PlanRequest(process=case.process, tolerance=case.tolerance, heuristic=h, seed=0)
            print(row(name, case.network, cell, base, case.cell, args.compensate), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
