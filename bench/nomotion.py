"""Time ``barcli plan --no-motion`` per case and heuristic, split into phases, old and new side by side.

    python bench/nomotion.py [--cases SP_arch,SP_arch:clearance=0.0004,IT_arch,SP_column,topopt_vault_tiny_S10]
                             [--heuristics stiffplan,z] [--old SRC] [--old-python PY] [--time-limit 300]
                             [--repeat 1] [--wall] [--json ROWS.json]

Each run is a fresh process that runs the real command line (``barcli.cli.main.main``) in-process, the
way the ``barcli`` executable does, with clocks wrapped around its phases:

- ``start-up``: from the parent's spawn to the end of every import (the interpreter, the CLI's own
  imports, and every module loaded for the first time later, wherever that happens);
- ``load``: reading and validating the design, the cell and the request (``barcli.api.load_*``);
- ``precompute``: the structural model, the motion planner's set-up (collision world), the heuristic
  (``stiffplan``'s stiffness-only sequence: also shown on its own) and the neighbourhoods;
- ``search``: the backward search (``RegressionSearch.run``: FEA checks and end-pose checks);
- ``export``: fit-up gaps, TCP paths and writing the plan file; ``other``: the rest of the command.

The phases are CPU seconds of the process (``--wall``: wall seconds), which other sessions' load
distorts far less than wall time; ``wall`` is the command's wall time as the parent measured it
(spawn to exit, the interpreter's shutdown included), ``CPU`` the process's CPU time to the end of the
command.

``--old SRC`` (a source tree, e.g. an unpacked ``git archive`` of main) runs the same cases with
``PYTHONPATH=SRC`` (and ``--old-python``, default this interpreter) at the same time as this checkout,
one process each, so the machine's load hits both alike; the table gives both rows and whether the plans are the same
(sequence; and with ``--reproducible`` the plan file byte for byte). A case ``NAME:clearance=M`` plans
with that request clearance (the Short Arch has no plan under the default 1 mm: bars 27 and 32 are
0.52 mm apart; its plain row times that refusal).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve()
PHASES = ("start-up", "load", "precompute", "search", "export", "other")


# -- the measured process ---------------------------------------------------------------------------
class _Clock:
    """Exclusive wall and CPU time per phase: a stack of phases, time goes to the innermost."""

    def __init__(self, start: float) -> None:
        self.stack = ["start-up"]
        self.t = start
        self.c = 0.0                     # process CPU time counts from the process's start
        self.acc: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self.stiffplan = [0.0, 0.0]

    def _charge(self) -> None:
        now, cpu = time.perf_counter(), time.process_time()
        top = self.stack[-1]
        self.acc[top] = self.acc.get(top, 0.0) + now - self.t
        self.cpu[top] = self.cpu.get(top, 0.0) + cpu - self.c
        self.t, self.c = now, cpu

    def push(self, name: str) -> None:
        self._charge()
        self.stack.append(name)

    def pop(self) -> None:
        self._charge()
        self.stack.pop()


def _wrap(clock: _Clock, owner, attr: str, phase: str) -> None:
    f = getattr(owner, attr, None)
    if f is None:
        return

    def timed(*a, **k):
        clock.push(phase)
        try:
            return f(*a, **k)
        finally:
            clock.pop()

    setattr(owner, attr, timed)


def _one(argv: list[str]) -> int:
    """Run ``barcli plan`` in this process with phase clocks; print the phases as JSON on the last line."""
    spawn = float(os.environ["NOMOTION_SPAWN"])        # the parent's time.time() at spawn
    start = time.perf_counter() - (time.time() - spawn)
    clock = _Clock(start)
    import importlib._bootstrap as boot

    find_and_load = boot._find_and_load
    depth = [0]

    def timed_import(*a, **k):           # first-time module loads, wherever they happen: start-up
        depth[0] += 1
        if depth[0] == 1:
            clock.push("start-up")
        try:
            return find_and_load(*a, **k)
        finally:
            if depth[0] == 1:
                clock.pop()
            depth[0] -= 1

    boot._find_and_load = timed_import
    import barcli.cli.main as cli_main
    from barcli import api, model
    from barcli.export import fitup, tcp
    from barcli.fea import StructuralModel
    from barcli.motion import MotionPlanner
    from barcli.search import planner, regression

    clock.push("other")
    for owner, attr in ((api, "load_design"), (api, "load_cell"), (api, "load_request")):
        _wrap(clock, owner, attr, "load")
    for owner, attr in ((StructuralModel, "from_network"), (MotionPlanner, "__init__"),
                        (MotionPlanner, "contact_conflicts"), (planner, "near_elements")):
        _wrap(clock, owner, attr, "precompute")
    heuristic = planner.make_heuristic

    def timed_heuristic(*a, **k):
        t0, c0 = time.perf_counter(), time.process_time()
        clock.push("precompute")
        try:
            return heuristic(*a, **k)
        finally:
            clock.pop()
            clock.stiffplan[0] += time.perf_counter() - t0
            clock.stiffplan[1] += time.process_time() - c0

    planner.make_heuristic = timed_heuristic
    _wrap(clock, regression.RegressionSearch, "run", "search")
    for owner, attr in ((fitup, "record_fit_up"), (tcp, "add_tcp_paths"), (model, "save_document")):
        _wrap(clock, owner, attr, "export")
    sys.argv = ["barcli", *argv]
    code = cli_main.main()               # no argv: the command line, as the barcli executable runs it
    clock.pop()
    out = {k: round(v, 4) for k, v in clock.acc.items()}
    out["cpu"] = {k: round(v, 4) for k, v in clock.cpu.items()}
    out["stiffplan"], out["cpu"]["stiffplan"] = (round(x, 4) for x in clock.stiffplan)
    out["cpu_total"] = round(time.process_time(), 4)
    out["code"] = code
    sys.stdout.flush()
    print("\n" + json.dumps(out))
    return 0


# -- the driver ------------------------------------------------------------------------------------
def _spawn(python: str, src: str | None, argv: list[str], workdir: Path) -> tuple[subprocess.Popen, float]:
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    t = time.time()
    env["NOMOTION_SPAWN"] = repr(t)
    p = subprocess.Popen([python, str(HERE), "--one", *argv], cwd=workdir, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    return p, time.perf_counter()


def _finish(p: subprocess.Popen, t0: float) -> dict:
    out, err = p.communicate()
    wall = time.perf_counter() - t0
    lines = [ln for ln in out.splitlines() if ln.strip()]
    try:
        row = json.loads(lines[-1])
    except (IndexError, json.JSONDecodeError):
        row = {"code": p.returncode, "error": (err or out).strip().splitlines()[-1:] or ["?"]}
    row["wall"] = round(wall, 3)
    row["message"] = " ".join((err.strip().splitlines() or [""])[:1] + lines[:-1])[:160]
    return row


def _plan_figures(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())["data"]
    except (OSError, ValueError, KeyError):
        return {}
    st = data.get("statistics") or {}
    return {"status": data.get("status"), "sequence": data.get("sequence"), "states": st.get("states_expanded"),
            "backtracks": st.get("backtracks"), "fea_checks": st.get("fea_checks"),
            "bytes": path.read_bytes()}


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        return _one(sys.argv[2:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="SP_arch,SP_arch:clearance=0.0004,IT_arch,SP_column,topopt_vault_tiny_S10")
    ap.add_argument("--heuristics", default="stiffplan,z")
    ap.add_argument("--old", default=None, help="source tree of the old version (PYTHONPATH)")
    ap.add_argument("--old-python", default=sys.executable)
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--wall", action="store_true", help="phases in wall seconds (default: CPU seconds)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--cases-dir", type=Path, default=None,
                    help="folder holding cases.json (default: $BARCLI_SHARED_CASES, else bench/cases)")
    args = ap.parse_args()
    from _cases import need_cases  # bench/_cases.py; imported here: a --one process times its own imports
    from barcli.importers.benchmark import default_cases_dir, load_case
    from barcli.model import save_document

    cases_dir = args.cases_dir or default_cases_dir()
    records = need_cases(__file__, cases_dir, [spec.partition(":")[0] for spec in args.cases.split(",")])
    if records is None:
        return 2
    work = Path(tempfile.mkdtemp(prefix="nomotion-"))
    trees = [("new", sys.executable, None)] + ([("old", args.old_python, str(Path(args.old).resolve()))]
                                               if args.old else [])
    rows = []
    print(f"load average at start: {', '.join(f'{x:.2f}' for x in os.getloadavg())}; {os.cpu_count()} cores")
    unit = "wall s" if args.wall else "CPU s"
    head = (f"| case | heuristic | tree | result | wall (s) | CPU (s) | start-up ({unit}) | load | precompute "
            f"(stiffplan) | search | export | other | states | FEA checks | same plan |")
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for spec in args.cases.split(","):
        name, _, opt = spec.partition(":")
        case = load_case(cases_dir, name, records)
        design = work / f"{name}.json"
        save_document(case.network, design)
        request = None
        if opt:
            key, _, value = opt.partition("=")
            request = work / f"{name}.{key}.request.json"
            request.write_text(json.dumps({key: float(value)}))
        for h in args.heuristics.split(","):
            for rep in range(args.repeat):
                running = []
                for tree, python, src in trees:
                    out = work / f"{name}.{opt or 'default'}.{h}.{tree}.plan.json"
                    argv = ["plan", str(design), "--cell", case.cell, "--tolerance", repr(case.tolerance),
                            "--heuristic", h, "--no-motion", "--time-limit", repr(args.time_limit),
                            "--reproducible", "--quiet", "-o", str(out)]
                    if request is not None:
                        argv += ["--request", str(request)]
                    running.append((tree, out, *_spawn(python, src, argv, work)))
                got = {}
                for tree, out, p, t0 in running:
                    row = _finish(p, t0)
                    row.update(_plan_figures(out))
                    got[tree] = row
                for tree, row in got.items():
                    same = ""
                    if tree == "new" and "old" in got:
                        o = got["old"]
                        same = ("bytes" if row.get("bytes") == o.get("bytes") and row.get("bytes") else
                                "sequence" if row.get("sequence") == o.get("sequence") else "NO")
                    result = row.get("status") or f"exit {row.get('code')}"
                    if result == "solved":
                        result = f"solved ({len(row.get('sequence') or [])})"
                    src = row if args.wall else row.get("cpu", {})
                    ph = {k: src.get(k, 0.0) for k in (*PHASES, "stiffplan")}
                    print(f"| {spec} | {h} | {tree} | {result} | {row['wall']:.2f} | {row.get('cpu_total', 0.0):.2f} | "
                          f"{ph['start-up']:.2f} | {ph['load']:.2f} | {ph['precompute']:.2f} ({ph['stiffplan']:.2f}) | "
                          f"{ph['search']:.2f} | {ph['export']:.2f} | {ph['other']:.2f} | {row.get('states', '-')} | "
                          f"{row.get('fea_checks', '-')} | {same} |", flush=True)
                    rows.append({"case": spec, "heuristic": h, "tree": tree, "repeat": rep, "same": same,
                                 **{k: v for k, v in row.items() if k != "bytes"}})
    print(f"load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
