"""The fixed cost of a portfolio race (``barcli plan --workers N``): cluster start, race, shut-down.

    python bench/portfolio_overhead.py [--case 1_exp_tets] [--workers 2] [--repeat 3] [--cases-dir bench/cases] [--cli]

On a tiny case the plan itself takes a moment, so what ``plan_portfolio`` spends beyond the
winner's own planning time is the fixed cost of the cluster: starting it and checking its
workers (``connect`` up to the yield), racing the members, and shutting it down once the
winner is known (``connect``'s exit). Prints each phase, the whole ``plan_portfolio`` call,
and the default configuration planned alone in this process, with the machine's load.
After each run it checks that no worker process of the cluster is left alive. The first run pays for
starting the worker processes' imports; later runs in the same process reuse them (as ``barcli serve``
and the API do), so the first row is what one ``barcli plan --workers`` pays.

``--cli`` times ``barcli plan DESIGN --workers N`` end to end instead (a new process each run: what a
user waits for), and lists any process of the run still alive after it exited.

Old against new, side by side: run it once with ``PYTHONPATH=OLD_CHECKOUT`` from outside the checkout.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path


def load() -> str:
    return f"load average {os.getloadavg()[0]:.1f} (1 min) on {os.cpu_count()} cores"


def descendants() -> set[int]:
    """Pids of this process's live descendants (the cluster's worker processes), from /proc; multiprocessing's
    own helpers (its resource tracker and fork server, one per process, gone with it) are not counted."""
    parent, cmd = {}, {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    parts = f.read().rsplit(")", 1)[1].split()
                with open(f"/proc/{d}/cmdline", "rb") as f:
                    cmd[int(d)] = f.read()
            except OSError:
                continue
            if parts[0] != "Z":
                parent[int(d)] = int(parts[1])
    out, todo = set(), [os.getpid()]
    while todo:
        p = todo.pop()
        for c, pp in parent.items():
            if pp == p and c not in out:
                out.add(c)
                todo.append(c)
    me = os.getpid()  # the helpers are this process's children; what the fork server forks (workers) counts
    return {p for p in out if not (parent.get(p) == me and (b"resource_tracker" in cmd.get(p, b"")
                                                            or b"forkserver" in cmd.get(p, b"")))}


def main() -> int:
    from barcli import api
    from barcli.batch import plan_portfolio
    from barcli.batch.cluster import connect
    from barcli.batch.tasks import Job, warm_up
    from barcli.importers.benchmark import default_cases_dir, load_case
    from barcli.model import PlanRequest

    from _cases import need_cases  # bench/_cases.py

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="1_exp_tets")
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir(),
                    help="folder holding cases.json (default: $BARCLI_SHARED_CASES, else bench/cases)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--cli", action="store_true", help="time `barcli plan --workers N` runs end to end")
    args = ap.parse_args()
    cases = need_cases(__file__, args.cases_dir, [args.case])
    if cases is None:
        return 2
    if args.cli:
        return cli_runs(args)

    warm_up()
    case = load_case(args.cases_dir, args.case, cases)
    req = PlanRequest(process=case.process, tolerance=case.tolerance, time_limit=args.time_limit)
    job = Job(name=args.case, design=case.network, cell=case.cell, request=req, design_name=args.case,
              cell_name=case.cell)
    print(f"portfolio 'default' on {args.workers} workers, case {args.case} ({len(case.network.bars)} bars); "
          f"{load()} at start")
    t0 = time.perf_counter()
    alone = api.plan(case.network, api.load_cell(case.cell), req, design_name=args.case, cell_name=case.cell)
    print(f"  stiffplan alone in this process: {time.perf_counter() - t0:.2f} s ({alone.status})")
    print("| run | start + check (s) | race (s) | shut-down (s) | phases total (s) | plan_portfolio (s) | winner "
          "planning (s) | left alive |")
    print("|---|---|---|---|---|---|---|---|")
    before = descendants()
    for r in range(args.repeat):
        t0 = time.perf_counter()
        cm = connect(args.workers)
        c = cm.__enter__()
        t1 = time.perf_counter()
        try:
            plan, winner, rows = plan_portfolio(job, "default", client=c)
        finally:
            t2 = time.perf_counter()
            cm.__exit__(None, None, None)
            t3 = time.perf_counter()
        left1 = descendants() - before
        t4 = time.perf_counter()
        plan, winner, rows = plan_portfolio(job, "default", workers=args.workers)
        t5 = time.perf_counter()
        left2 = descendants() - before
        won = next(x for x in rows if x["member"] == winner)
        print(f"| {r + 1} | {t1 - t0:.2f} | {t2 - t1:.2f} | {t3 - t2:.2f} | {t3 - t0:.2f} | {t5 - t4:.2f} | "
              f"{winner} {won.get('planning_time') or 0:.2f} | {len(left1) + len(left2)} |", flush=True)
    print(f"({load()} at the end)")
    return 0


def processes_of(marker: str) -> list[str]:
    """Live processes whose command line or environment holds ``marker`` (a run's output folder)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit() and int(d) != os.getpid():
            try:
                with open(f"/proc/{d}/environ", "rb") as f:
                    env = f.read()
                with open(f"/proc/{d}/cmdline", "rb") as f:
                    cmd = f.read()
            except OSError:
                continue
            if marker.encode() in env or marker.encode() in cmd:
                out.append(f"{d}: {cmd[:120]!r}")
    return out


def cli_runs(args) -> int:
    """``barcli plan`` with --workers on the case, ``--repeat`` times, each in a new process."""
    import subprocess
    import sys
    import tempfile

    from barcli.importers.benchmark import load_case
    from barcli.model import save_document

    barcli = Path(sys.executable).parent / "barcli"
    case = load_case(args.cases_dir, args.case)
    with tempfile.TemporaryDirectory(prefix="barcli-overhead-") as tmp:
        design = Path(tmp) / f"{args.case}.json"
        save_document(case.network, design)
        print(f"barcli plan {args.case} --workers {args.workers} ({len(case.network.bars)} bars), "
              f"barcli from {Path(__import__('barcli').__file__).parent}; {load()} at start")
        print("| run | wall (s) | exit | processes left after exit |")
        print("|---|---|---|---|")
        for r in range(args.repeat):
            marker = f"BARCLI_OVERHEAD_RUN={tmp}-{r}"
            env = {**os.environ, "BARCLI_OVERHEAD_RUN": f"{tmp}-{r}"}
            t0 = time.perf_counter()
            p = subprocess.run([str(barcli), "plan", str(design), "--cell", case.cell, "--process", case.process,
                                "--tolerance", str(case.tolerance), "--time-limit", str(args.time_limit),
                                "--workers", str(args.workers), "-o", str(Path(tmp) / f"{r}.plan.json"), "--quiet"],
                               env=env, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            time.sleep(0.5)  # a process still exiting is not left behind
            left = processes_of(marker)
            print(f"| {r + 1} | {wall:.2f} | {p.returncode} | {len(left)} |", flush=True)
            for line in left:
                print(f"    left: {line}")
            if p.returncode:
                print("    " + p.stderr.strip().replace("\n", "\n    "))
    print(f"({load()} at the end)")
    return 0


if __name__ == "__main__":  # Dask spawns its workers: they re-import this module
    raise SystemExit(main())
