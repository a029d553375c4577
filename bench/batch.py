"""Batches and portfolios on Dask: a 12-design sweep sequentially vs ``--workers 2``; portfolio vs single configurations.

    python bench/batch.py [--workers 2] [--out /tmp/barcli-bench-batch] [--skip-sweep] [--skip-portfolio]
                          [--cases IA_Arch_subset_4_tets,SP_column,topopt-101_tiny] [--cases-dir bench/cases] [--time-limit 120]

Part 1 sweeps the tetrahedral-chain arch of barcli.examples (width 0.15 m) over bar count (n_tets 4, 5,
6: 15, 18 and 21 bars) and span (0.8-1.2 m), with motions: plans of 5-25 s each, the size a
Grasshopper sweep of a small pavilion asks for. Three of the variants cannot be built by
construction (bars that cross or come closer than the clearance without a joint: barcli refuses
them at once). The same 12 jobs are planned one after another in this process (imports warmed
first) and then with ``run_batch(workers=N)``, whose time includes starting the LocalCluster. The
plans of both runs are compared (same sequence, same deformations). Last, the same jobs go through a
plain process pool of as many processes (no Dask, imports warmed in each): what two processes on this
machine can do at best, against which the cluster's speed-up is measured.

Part 2 races the ``default`` portfolio (stiffplan, z, random seeds 1 and 2) on a LocalCluster of
``--workers`` processes (start-up included) against the default configuration (stiffplan) and the
other informed one (z) each run alone in this process, on paper cases from bench/cases.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Optional

from barcli import api
from barcli.batch import collect_jobs, plan_portfolio, run_batch
from barcli.batch.tasks import Job
from barcli.examples import tet_chain_arch
from barcli.model import save_document

CELL = "abb_irb4600_40_255_track"
# 9-bar arches over span, 12-bar ones, and three variants whose bars collide
SWEEP = [(4, s) for s in (0.8, 0.9, 1.0, 1.1, 1.2)] + [(5, s) for s in (0.8, 0.9, 1.0, 1.1, 1.2)] + [(6, s) for s in (0.8, 0.9)]
WIDTH = 0.15  # m, circumradius of the chain's cross-section


def load() -> str:
    return f"load average {os.getloadavg()[0]:.1f} (1 min) on {os.cpu_count()} cores"


def write_sweep(folder: Path) -> Path:
    """The 12 designs and their manifest (parameters n_tets, span_m); returns the manifest path."""
    folder.mkdir(parents=True, exist_ok=True)
    variants = []
    for n, span in SWEEP:
        name = f"arch_n{n}_s{span:.2f}"
        save_document(tet_chain_arch(n_tets=n, span=span, width=WIDTH, name=name), folder / f"{name}.json")
        variants.append({"name": name, "design": f"{name}.json", "parameters": {"n_tets": n, "span_m": span}})
    manifest = folder / "manifest.json"
    manifest.write_text(json.dumps({"version": 1, "variants": variants}, indent=1))
    return manifest


def sequential(jobs: list[Job]) -> tuple[float, dict]:
    """Plan the jobs one after another in this process; returns (seconds, name -> plan or failure text)."""
    from barcli.errors import BarcliError

    _warm()  # the imports (PyBullet, OMPL, FEA), so the sequential time is planning only
    out = {}
    t0 = time.perf_counter()
    for job in jobs:
        try:
            out[job.name] = api.plan(job.design, job.cell, job.request, design_name=job.design_name,
                                     cell_name=job.cell_name)
        except BarcliError as e:
            out[job.name] = str(e)
    return time.perf_counter() - t0, out


def _warm() -> None:
    api.plan(tet_chain_arch(n_tets=1, span=0.5, width=0.12), CELL, {"motion": False})


def _plan_one(job: Job) -> tuple[str, Optional[tuple], float]:
    """One job in a pool process: (status or failure text, (sequence, max deformation per step) of a
    plan, planning wall seconds)."""
    from barcli.errors import BarcliError

    t0 = time.perf_counter()
    try:
        plan = api.plan(job.design, job.cell, job.request, design_name=job.design_name, cell_name=job.cell_name)
        status, shape = plan.status, _shape(plan)
    except BarcliError as e:
        status, shape = f"failed: {e}", None
    return status, shape, time.perf_counter() - t0


def _shape(plan) -> tuple:
    """What two runs of one job must agree on: the sequence and every step's max deformation."""
    return tuple(plan.sequence), tuple(st.max_deformation for st in plan.steps)


def pooled(jobs: list[Job], workers: int) -> tuple[float, dict]:
    """The jobs on a plain process pool (no Dask): ``workers`` spawned processes, imports warmed in each,
    one job per submission, as a worker frees up (the same dynamic scheduling a cluster does). Time
    includes starting the processes. Returns (seconds, name -> ``_plan_one``'s answer)."""
    import multiprocessing as mproc
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers, mp_context=mproc.get_context("spawn"), initializer=_warm) as ex:
        futures = {job.name: ex.submit(_plan_one, job) for job in jobs}
        out = {name: f.result() for name, f in futures.items()}
    return time.perf_counter() - t0, out


def part_sweep(args) -> None:
    folder = Path(args.out)
    manifest = write_sweep(folder / "sweep")
    jobs = collect_jobs(manifest=manifest, cell=CELL, overrides={"time_limit": args.time_limit},
                        out_dir=folder / "out")
    print(f"## Sweep: {len(jobs)} designs ({load()} at start)", flush=True)
    t_seq, seq = sequential(jobs)
    print(f"sequential (one process): {t_seq:.1f} s ({load()})", flush=True)
    t0 = time.perf_counter()
    res = run_batch(jobs, folder / "out", workers=args.workers)
    t_par = time.perf_counter() - t0
    print(f"run_batch --workers {args.workers}: {t_par:.1f} s, including the LocalCluster start ({load()})")
    print(f"speed-up: {t_seq / t_par:.2f}x", flush=True)
    t_pool, pool = pooled(jobs, args.workers)
    print(f"plain process pool of {args.workers} (no Dask; the machine's own ceiling for these jobs): {t_pool:.1f} s, "
          f"speed-up {t_seq / t_pool:.2f}x ({load()})\n")
    print("| design | n_tets | span (m) | status | sequential (s) | on the cluster (s) | in the plain pool (s) | same plan |")
    print("|---|---|---|---|---|---|---|---|")
    for job, row in zip(jobs, res.rows):
        s = seq[job.name]
        if isinstance(s, str):
            same, t_s = row["status"] == "failed" and row["plan"] is None, "-"
        else:
            from barcli.model import load_document

            p = load_document(folder / "out" / row["plan"], "Plan") if row["plan"] else None
            same = p is not None and _shape(p) == _shape(s) == pool[job.name][1]
            t_s = f"{s.statistics.wall_time:.1f}"
        t_c = f"{row['planning_time']:.1f}" if row["planning_time"] is not None else "-"
        status_p, _, t_p = pool[job.name]
        same = same and (status_p == "solved") == (row["status"] == "solved")
        why = "" if row["status"] == "solved" else f": {row['failure_reason'][:60]}"
        print(f"| {job.name} | {job.parameters['n_tets']} | {job.parameters['span_m']} | {row['status']}{why} | "
              f"{t_s} | {t_c} | {t_p:.1f} | {'yes' if same else 'NO'} |", flush=True)
    print(f"\nsummary: {folder / 'out' / 'summary.html'}\n")


def part_portfolio(args) -> None:
    from barcli.importers.benchmark import load_case
    from barcli.model import PlanRequest

    print(f"## Portfolio 'default' on {args.workers} workers vs single configurations ({load()} at start)\n")
    print("| case | bars | stiffplan alone, the default (s) | z alone (s) | portfolio on the cluster (s) | winner |")
    print("|---|---|---|---|---|---|")
    for name in args.cases.split(","):
        case = load_case(args.cases_dir, name)
        cell = api.load_cell(case.cell)
        base = PlanRequest(process=case.process, tolerance=case.tolerance, time_limit=args.time_limit)
        single = {}
        for h, seed in (("stiffplan", 0), ("z", 0)):
            req = PlanRequest.model_validate({**base.model_dump(), "heuristic": h, "seed": seed})
            t0 = time.perf_counter()
            p = api.plan(case.network, cell, req, design_name=name, cell_name=case.cell)
            single[h] = (time.perf_counter() - t0, p.status)
        job = Job(name=name, design=case.network, cell=case.cell, request=base, design_name=name, cell_name=case.cell)
        t0 = time.perf_counter()
        plan, winner, _ = plan_portfolio(job, "default", workers=args.workers)
        t_pf = time.perf_counter() - t0

        def cell_text(h):
            t, status = single[h]
            return f"{t:.1f}" + ("" if status == "solved" else f" ({status})")

        print(f"| {name} | {len(case.network.bars)} | {cell_text('stiffplan')} | {cell_text('z')} | "
              f"{t_pf:.1f} ({plan.status}) | {winner} |", flush=True)
    print(f"\n({load()} at the end)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="/tmp/barcli-bench-batch")
    ap.add_argument("--time-limit", type=float, default=120.0)
    from barcli.importers.benchmark import default_cases_dir

    from _cases import need_cases  # bench/_cases.py

    ap.add_argument("--cases", default="IA_Arch_subset_4_tets,SP_column,topopt-101_tiny")
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir(), help="folder holding cases.json")
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument("--skip-portfolio", action="store_true")
    args = ap.parse_args()
    if not args.skip_portfolio and need_cases(__file__, args.cases_dir, args.cases.split(",")) is None:
        return 2  # before the sweep's minutes of planning, not after them
    if not args.skip_sweep:
        part_sweep(args)
    if not args.skip_portfolio:
        part_portfolio(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
