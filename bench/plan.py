"""Plan every benchmark case (bench/cases), per heuristic, and print a table next to the paper's times.

    python bench/plan.py [--cases SP_arch,IT_arch] [--cases-dir bench/cases] [--heuristics stiffplan,z]
                         [--no-motion] [--time-limit 600] [--check] [--json ROWS.json]

``--check`` times each solved plan (not counted in the wall time) and runs ``barcli check`` on it:
the table then says whether the plan is sound and its smallest clearance (check's own measure).
Times are the wall and the CPU seconds of ``api.plan`` in this process (CPU is what the planner
itself spent, which other sessions' load distorts far less) and wall seconds per element of the design.
Columns also give the largest fit-up gap and the largest displacement of a built bar near the
robot that the plan records (issue 13). The script runs against any barcli version that has
``barcli.api`` (missing figures print "-"), so old and new can be compared side by side:
``/path/to/old/.venv/bin/python bench/plan.py ...`` in one shell, this checkout's in another.

Cases come from bench/cases (or $BARCLI_SHARED_CASES), placed as the paper planned them and with the
reference implementation's figures on this kind of machine (2 cores), all from bench/cases/cases.json
(barcli.importers.benchmark): Short Arch 74-98 s, Tall Arch 112-164 s, Column and full Vault unsolved.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from barcli import api
from barcli.importers.benchmark import default_cases_dir, load_case
from barcli.model import PlanRequest
from barcli.robot import load_cell

from _cases import need_cases  # bench/_cases.py


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="", help="comma-separated case names (default: every case)")
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir(), help="folder holding cases.json")
    ap.add_argument("--heuristics", default="stiffplan,z")
    ap.add_argument("--time-limit", type=float, default=600.0)
    ap.add_argument("--no-motion", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--check", action="store_true", help="time and barcli-check every solved plan")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON here")
    args = ap.parse_args()
    names = [n for n in args.cases.split(",") if n]
    cases = need_cases(__file__, args.cases_dir, names)
    if cases is None:
        return 2
    names = names or sorted(cases.cases)
    rows: list[dict] = []
    print("| case | process | bars | heuristic | found | wall time (s) | CPU (s) | s per element | states | backtracks "
          "| max deformation (mm) | tolerance (mm) | max fit-up gap (mm) | max displacement near robot (mm) | check | min clearance (mm) "
          "| paper (min) | reference here (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        case = load_case(args.cases_dir, name, cases)
        ref = case.record.reference.summary() if case.record.reference else "-"
        cell = load_cell(case.cell)
        for h in args.heuristics.split(","):
            req = PlanRequest(process=case.process, tolerance=case.tolerance, heuristic=h, seed=args.seed,
                              time_limit=args.time_limit, motion=not args.no_motion)
            t0, c0 = time.perf_counter(), time.process_time()
            plan = api.plan(case.network, cell, req, timed=False, design_name=name, cell_name=case.cell)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            st = plan.statistics
            row = {"case": name, "process": case.process, "bars": len(case.network.bars), "heuristic": h,
                   "solved": plan.status == "solved",
                   "reason": plan.report.reason if plan.report and plan.status != "solved" else "",
                   "wall_time_s": round(wall, 2), "cpu_time_s": round(cpu, 2),
                   "s_per_element": round(wall / max(1, len(case.network.bars)), 3), "states": st.states_expanded, "backtracks": st.backtracks,
                   "max_deformation_mm": _mm(max((s.max_deformation or 0.0) for s in plan.steps)
                                             if plan.steps else None),
                   "tolerance_mm": case.tolerance * 1e3,
                   "max_fit_up_gap_mm": _mm(_largest(plan, "fit_up_gap")),
                   "max_displacement_near_robot_mm": _mm(_largest(plan, "max_displacement_near_robot")),
                   "check": None, "min_clearance_mm": None, "check_problems": []}
            if args.check and plan.status == "solved" and not args.no_motion:
                row.update(_check(plan, case, cell, req))
            rows.append(row)
            print(_line(row, case, ref), flush=True)
            if args.json:
                args.json.write_text(json.dumps(rows, indent=1))
    return 0


def _mm(v) -> "float | None":
    return None if v is None else round(float(v) * 1e3, 3)


def _largest(plan, field: str):
    """Largest per-step figure ``field`` (m) the plan records, None when no step records it."""
    vals = [getattr(s, field, None) for s in plan.steps]
    vals = [v for v in vals if v is not None]
    return max(vals) if vals else None


def _check(plan, case, cell, req) -> dict:
    """Time the plan (as barcli plan does) and run barcli check on it: sound, min clearance, problems."""
    from barcli.export.timing import time_parameterize_plan
    from barcli.robot import RobotKinematics

    timed = time_parameterize_plan(plan, RobotKinematics.from_cell(cell), req)
    rep = api.check(timed, design=case.network, cell=cell)
    clear = getattr(rep, "min_clearance", None)
    return {"check": rep.ok, "min_clearance_mm": _mm(clear),
            "check_problems": [p.line() for p in rep.problems[:5]]}


def _fmt(v, spec: str = ".2f") -> str:
    return "-" if v is None else format(v, spec)


def _line(r: dict, case, ref: str) -> str:
    found = "yes" if r["solved"] else "no: " + r["reason"]
    chk = "-" if r["check"] is None else ("sound" if r["check"] else f"{len(r['check_problems'])}+ problems")
    return (f"| {r['case']} | {r['process']} | {r['bars']} | {r['heuristic']} | {found} | {r['wall_time_s']:.1f} | "
            f"{r['cpu_time_s']:.1f} | {r['s_per_element']:.2f} | {r['states']} | {r['backtracks']} | {_fmt(r['max_deformation_mm'])} | {r['tolerance_mm']:.1f} | "
            f"{_fmt(r['max_fit_up_gap_mm'])} | {_fmt(r['max_displacement_near_robot_mm'])} | {chk} | "
            f"{_fmt(r['min_clearance_mm'], '.3f')} | {case.paper_minutes if case.paper_minutes else '-'} | {ref} |")


if __name__ == "__main__":
    sys.exit(main())
