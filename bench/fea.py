"""Benchmark of barcli's partial-structure FEA on the benchmark designs (bench/cases), PyNite as the yardstick.

For each case: the full-structure max deformation (barcli, PyNite, the reference implementation's
figure from bench/cases/cases.json), the worst step along the z build order (barcli's default connector
rule and the reference's "either" rule, next to the reference's figure), the median wall time of one
uncached check of the full structure per solver backend, the median over every prefix of the z build order (the partial structures a planner meets), and
the time PyNite (PyNiteFEA) takes to analyse the same model, as a ratio. Timings are medians of
``--repeat`` runs; the minimum is printed too because the machine is shared (see the load average).

    python bench/fea.py [--cases-dir bench/cases] [--repeat 200] [--cases SP_arch,topopt_vault_tiny_S10]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from barcli.fea import StructuralModel  # noqa: E402
from barcli.fea.solver import available_backends  # noqa: E402
from barcli.importers import import_file  # noqa: E402
from barcli.importers.benchmark import default_cases_dir  # noqa: E402

from _cases import need_cases  # noqa: E402  (bench/_cases.py)

DEFAULT_CASES = ("SP_arch,IT_arch,SP_column,topopt_vault_tiny_S10,IA_Arch_subset_4_tets,"
                 "topopt-101_tiny,topopt-100,C_shape")


def timed(fn, repeat: int) -> tuple[float, float]:
    """(median, min) wall time in seconds of ``fn()``."""
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


def cpu_timed(fn, repeat: int) -> float:
    """Median CPU time of this thread in seconds (less sensitive than wall time to a shared machine)."""
    ts = []
    for _ in range(repeat):
        t0 = time.thread_time()
        fn()
        ts.append(time.thread_time() - t0)
    return statistics.median(ts)


def z_order(net, model) -> list[int]:
    """Lowest axis midpoint first, each next bar touching the built part or the ground (z heuristic)."""
    mid = {b.id: 0.5 * (b.axis.start[2] + b.axis.end[2]) for b in net.bars}
    nbrs = net.neighbours()
    grounded = net.grounded_bar_ids()
    built, left = [], set(net.bar_ids)
    while left:
        ok = [b for b in left if b in grounded or nbrs[b] & set(built)] or list(left)
        b = min(ok, key=lambda i: (mid[i], i))
        built.append(b)
        left.remove(b)
    return built


def pynite_model(model: StructuralModel):
    """The same frame (nodes, members with their own sections, fixities, self-weight) in PyNite."""
    from Pynite import FEModel3D

    mesh = model.mesh
    fe = FEModel3D()
    for i, p in enumerate(mesh.points):
        fe.add_node(f"N{i}", *map(float, p))
    kinds = {}
    for e, (a, b) in enumerate(mesh.ends):
        A, Iy, Iz, J, E, G = mesh.props[e]
        key = (A, Iy, Iz, J, E, G)
        if key not in kinds:
            kinds[key] = f"S{len(kinds)}"
            fe.add_material(kinds[key], E, G, E / (2 * G) - 1, 0.0)
            fe.add_section(kinds[key], A, Iy, Iz, J)
        fe.add_member(f"M{e}", f"N{a}", f"N{b}", kinds[key], kinds[key])
        w = float(mesh.weight[e])
        fe.add_member_dist_load(f"M{e}", "FZ", -w, -w)
    for i in np.flatnonzero(mesh.fixed):
        fe.def_support(f"N{i}", True, True, True, True, True, True)
    return fe


def pynite_max(fe, n_nodes: int) -> float:
    d = np.array([[fe.nodes[f"N{i}"].DX["Combo 1"], fe.nodes[f"N{i}"].DY["Combo 1"], fe.nodes[f"N{i}"].DZ["Combo 1"]]
                  for i in range(n_nodes)])
    return float(np.linalg.norm(d, axis=1).max())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir(), help="folder holding cases.json")
    ap.add_argument("--cases", default=DEFAULT_CASES, help="comma-separated case names")
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--pynite-repeat", type=int, default=3)
    ap.add_argument("--no-pynite", action="store_true")
    args = ap.parse_args()
    names = args.cases.split(",")
    cases = need_cases(__file__, args.cases_dir, names)
    if cases is None:
        return 2
    records = {n: cases.cases[n] for n in names}
    backends = available_backends()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; backends: {', '.join(backends)}; "
          f"{args.repeat} runs per median")
    cols = ["case", "bars", "nodes/elems", "DOF", "max mm", "ref mm", "PyNite mm",
            "z worst mm (both / either)", "ref z worst mm"]
    cols += [f"full {b} ms (min)" for b in backends] + [f"full {backends[0]} CPU ms", "z-prefix median ms",
                                                        "PyNite ms", "PyNite / barcli"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for name in names:
        rec = records[name]
        ref = rec.reference.full_max_deformation_mm if rec.reference else None
        ref_z = rec.reference.z_order_worst_mm if rec.reference else None
        net = import_file(args.cases_dir / "raw" / rec.raw)
        ids = net.bar_ids
        row = [name, str(len(ids))]
        models = {b: StructuralModel.from_network(net, backend=b) for b in backends}
        m = models[backends[0]]
        res = m.analyze(ids)
        row += [f"{m.mesh.n_nodes}/{m.mesh.n_elements}", str(m.solver.n), f"{res.max_displacement * 1e3:.5f}",
                f"{ref:g}" if ref else "-"]
        t_pn = None
        if not args.no_pynite:
            try:
                fe = pynite_model(m)
                t_pn, _ = timed(lambda: fe.analyze_linear(check_stability=False, check_statics=False),
                                args.pynite_repeat)
                row.append(f"{pynite_max(fe, m.mesh.n_nodes) * 1e3:.5f}")
            except ImportError:
                row.append("n/a")
        else:
            row.append("-")
        seq = z_order(net, m)
        worst = []
        for mode in ("both", "either"):
            mz = m if mode == "both" else StructuralModel.from_network(net, connectors=mode)
            ds = [r.max_displacement for r in mz.history(seq) if r.feasible]
            worst.append(f"{max(ds) * 1e3:.3f}" if ds else "-")
        row += [" / ".join(worst), f"{ref_z:g}" if ref_z else "-"]
        t_best = None
        for b in backends:
            med, mn = timed(lambda: models[b].analyze(ids), args.repeat)
            t_best = med if t_best is None else min(t_best, med)
            row.append(f"{med * 1e3:.3f} ({mn * 1e3:.3f})")
        row.append(f"{cpu_timed(lambda: m.analyze(ids), args.repeat) * 1e3:.3f}")
        prefixes = [seq[:k] for k in range(1, len(seq) + 1)]
        reps = max(1, args.repeat // len(prefixes))
        ts = []
        for _ in range(reps):
            for p in prefixes:
                t0 = time.perf_counter()
                m.analyze(p)
                ts.append(time.perf_counter() - t0)
        row.append(f"{statistics.median(ts) * 1e3:.3f}")
        row.append(f"{t_pn * 1e3:.0f}" if t_pn else "-")
        row.append(f"{t_pn / t_best:.0f}x" if t_pn else "-")
        print("| " + " | ".join(row) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
