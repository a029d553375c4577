"""Extrusion planning at scale: synthetic frames of 100 ... 1000 elements, seconds per placed element against n.

    python bench/scale.py [--kinds lattice,shell,tower] [--sizes 100,200,400,700,1000] [--no-motion]
                          [--heuristic stiffplan] [--time-limit 600] [--seed 0]
                          [--plot docs/scale_extrusion.png | --no-plot] [--json FILE]
    python bench/scale.py --replot FILE.json [FILE.json ...] [--plot PNG]

``--replot``: no planning; the rows of ``--json`` files (e.g. one per kind, run as two processes on
two cores) tabled and drawn together.

The frames are ``barcli.examples.synthetic_extrusion`` (RSS 2020 benchmark kind: PLA, 3 mm filament,
nodes shared, grounded on the build plate, printable by construction) in the IRB 120 extruder cell
(``abb_irb120_3_58/extruder``, where bench/cases places its extrusion designs), planned in this process
(one process, motions planned unless ``--no-motion``) with the extrusion tolerance 1.5 mm. "placed" is
the plan's length when solved, else how many elements the backward search removed (its deepest
partial sequence). The load average before and after each run is printed: the machine may be shared;
the process's CPU time (``CPU (s)``, and per placed element, what the plot shows) is what the planner
itself spent, which a shared machine stretches less than the wall time.
Exit 2 when it cannot run (bad arguments, an unwritable plot, a missing cell), with a one-line message.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import time
from pathlib import Path

CELL = "abb_irb120_3_58/extruder"
TOLERANCE = 0.0015  # m, the extrusion benchmarks' tolerance (bench/cases/cases.json)
DEFAULT_PLOT = Path(__file__).resolve().parents[1] / "docs" / "scale_extrusion.png"


def _sizes(text: str) -> list[int]:
    try:
        out = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--sizes wants comma-separated integers, got {text!r}") from None
    if not out or any(not 10 <= n <= 5000 for n in out):
        raise argparse.ArgumentTypeError(f"--sizes wants integers within 10..5000, got {text!r}")
    return out


def _load() -> str:
    try:
        return " ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - platforms without getloadavg
        return "?"


def run_one(kind: str, n: int, motion: bool, heuristic: str, time_limit: float, seed: int, cell) -> dict:
    """Plan one synthetic frame; its figures as a dict (seconds, counts)."""
    from barcli import api
    from barcli.examples import synthetic_extrusion
    from barcli.model import PlanRequest

    net = synthetic_extrusion(kind, n)
    req = PlanRequest(process="extrusion", tolerance=TOLERANCE, heuristic=heuristic, seed=seed,
                      time_limit=time_limit, motion=motion)
    load0 = _load()
    t0, c0 = time.perf_counter(), time.process_time()
    plan = api.plan(net, cell, req, timed=False, design_name=net.name, cell_name=CELL)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    st = plan.statistics
    solved = plan.status == "solved"
    placed = len(plan.sequence) if solved else len(plan.report.deepest_sequence if plan.report else [])
    return {"kind": kind, "n": n, "heuristic": heuristic, "elements": len(net.bars), "solved": solved,
            "why": "" if solved else (plan.report.reason if plan.report else plan.status),
            "time_s": wall, "states": st.states_expanded, "backtracks": st.backtracks, "placed": placed,
            "s_per_element": wall / placed if placed else float("nan"), "cpu_s": cpu,
            "cpu_s_per_element": cpu / placed if placed else float("nan"),
            "fea_s": st.time_in.get("fea", 0.0), "primitives_s": st.time_in.get("element_primitives", 0.0),
            "transit_s": st.time_in.get("transit_transfer", 0.0), "load_before": load0, "load_after": _load()}


def row(r: dict) -> str:
    found = "yes" if r["solved"] else f"no: {r['why']}"
    return (f"| {r['kind']} | {r['n']} | {r['elements']} | {found} | {r['time_s']:.1f} | {r['states']} | "
            f"{r['backtracks']} | {r['placed']} | {r['s_per_element']:.3f} | {r['cpu_s']:.1f} | "
            f"{r['cpu_s_per_element']:.3f} | {r['fea_s']:.1f} | "
            f"{r['primitives_s']:.1f} | {r['load_before']} / {r['load_after']} |")


HEADER = ("| kind | n | elements | solved | time (s) | states | backtracks | placed | s per placed element "
          "| CPU (s) | CPU s per placed element | FEA (s) | primitives (s) | load before / after |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def plot(rows: list[dict], path: Path, title: str) -> None:
    """CPU seconds per placed element against n, one line per kind and heuristic (hollow markers: not
    solved), as a PNG."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from barcli.model import write_atomic

    fig = Figure(figsize=(7.0, 4.2), dpi=100, layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    for kind, h in sorted({(r["kind"], r.get("heuristic", "")) for r in rows}):
        rs = sorted((r for r in rows if r["kind"] == kind and r.get("heuristic", "") == h and r["placed"]),
                    key=lambda r: r["elements"])
        if not rs:
            continue
        line, = ax.plot([r["elements"] for r in rs], [r["cpu_s_per_element"] for r in rs], "-",
                        label=f"{kind}, {h}" if h else kind)
        for r in rs:
            ax.plot([r["elements"]], [r["cpu_s_per_element"]], "o", color=line.get_color(),
                    markerfacecolor=line.get_color() if r["solved"] else "none")
    ax.set_xlabel("elements n")
    ax.set_ylabel("CPU seconds per placed element")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, title="filled: solved, hollow: not solved", title_fontsize=7)
    ax.set_title(title, fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    write_atomic(path, buf.getvalue())


def replot(files: list[Path], out: Path) -> int:
    """Table and plot the rows of ``--json`` files together (exit 2 on a file that is not one)."""
    rows, modes = [], set()
    for f in files:
        try:
            doc = json.loads(f.read_text())
            rows.extend(doc["rows"])
            modes.add((doc["mode"], doc["heuristic"]))
        except (OSError, ValueError, KeyError, TypeError) as e:
            print(f"bench/scale.py: {f} is not a --json file of this script ({type(e).__name__}: {e})", file=sys.stderr)
            return 2
    if len(modes) != 1:
        print(f"bench/scale.py: the files mix runs ({sorted(modes)}); replot one mode and heuristic", file=sys.stderr)
        return 2
    (mode, heuristic), = modes
    print(HEADER)
    for r in rows:
        print(row(r))
    plot(rows, out, f"synthetic extrusion frames, {mode}, {heuristic}, one process per kind")
    print(f"wrote {out}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinds", default="lattice,shell,tower", help="comma-separated: lattice, shell, tower")
    ap.add_argument("--sizes", type=_sizes, default=_sizes("100,200,400,700,1000"), help="element counts n")
    ap.add_argument("--no-motion", action="store_true", help="end poses only (the sequence, FEA, IK, collisions)")
    ap.add_argument("--heuristic", default="stiffplan")
    ap.add_argument("--time-limit", type=float, default=600.0, help="seconds per frame")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plot", type=Path, default=DEFAULT_PLOT, help="PNG written at the end")
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON here")
    ap.add_argument("--replot", type=Path, nargs="+", default=None, metavar="JSON",
                    help="no planning: table and plot the rows of these --json files together")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    if args.replot:
        return replot(args.replot, args.plot)
    from barcli.errors import BarcliError
    from barcli.examples import SYNTHETIC_KINDS
    from barcli.search.heuristics import HEURISTICS

    kinds = [k for k in args.kinds.split(",") if k]
    bad = [k for k in kinds if k not in SYNTHETIC_KINDS]
    if bad or not kinds:
        print(f"bench/scale.py: unknown kind(s) {', '.join(bad) or '(none)'}; one of {', '.join(SYNTHETIC_KINDS)}",
              file=sys.stderr)
        return 2
    if args.heuristic not in HEURISTICS:
        print(f"bench/scale.py: unknown heuristic {args.heuristic!r}; one of {', '.join(HEURISTICS)}",
              file=sys.stderr)
        return 2
    if not args.time_limit > 0:
        print("bench/scale.py: --time-limit must be positive", file=sys.stderr)
        return 2
    outputs = ([] if args.no_plot else [args.plot]) + ([args.json] if args.json else [])
    for out in outputs:  # fail now, not after an hour of planning
        folder = out.resolve().parent
        if not folder.is_dir() or not os.access(folder, os.W_OK) or out.is_dir():
            print(f"bench/scale.py: cannot write {out} (no writable folder {folder})", file=sys.stderr)
            return 2
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("bench/scale.py: matplotlib is missing (pip install -e . installs it)", file=sys.stderr)
        return 2
    try:
        from barcli import api
        cell = api.load_cell(CELL)
    except BarcliError as e:
        print(f"bench/scale.py: {e}", file=sys.stderr)
        return 2
    mode = "end poses only (--no-motion)" if args.no_motion else "motions planned"
    print(f"extrusion at scale, {CELL}, {mode}, heuristic {args.heuristic}, seed {args.seed}, "
          f"{args.time_limit:g} s limit, one process; load average (1, 5, 15 min) at start: {_load()}")
    print(HEADER, flush=True)
    rows = []
    for kind in kinds:
        for n in args.sizes:
            try:
                r = run_one(kind, n, not args.no_motion, args.heuristic, args.time_limit, args.seed, cell)
            except BarcliError as e:
                print(f"bench/scale.py: {kind} {n}: {e}", file=sys.stderr)
                return 1
            rows.append(r)
            print(row(r), flush=True)
    for kind in kinds:
        rs = sorted((r for r in rows if r["kind"] == kind and r["placed"]), key=lambda r: r["elements"])
        if len(rs) >= 2:
            print(f"{kind}: CPU seconds per placed element {rs[-1]['cpu_s_per_element']:.3f} at {rs[-1]['elements']} / "
                  f"{rs[0]['cpu_s_per_element']:.3f} at {rs[0]['elements']} = "
                  f"x{rs[-1]['cpu_s_per_element'] / rs[0]['cpu_s_per_element']:.2f} (goal <= x2 from 100 to 1000)")
    if args.json:
        from barcli.model import write_atomic
        write_atomic(args.json, json.dumps({"mode": mode, "heuristic": args.heuristic, "seed": args.seed,
                                            "time_limit_s": args.time_limit, "rows": rows}, indent=1) + "\n")
    if not args.no_plot:
        plot(rows, args.plot, f"synthetic extrusion frames, {mode}, {args.heuristic}, one process")
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
