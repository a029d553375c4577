"""``barcli analyze DESIGN.json``: self-weight deformation of a design, a partial structure or a sequence.

Text output counts steps from 1 (step k: the first k elements built); the JSON ``step`` and
``worst_step`` fields are 0-based indices into ``steps``.

Exit codes: 0 every analysed structure is feasible and within the tolerance; 1 some structure
is infeasible (floating part, mechanism) or deforms more than the tolerance; 2 unreadable
input or bad usage (as ``barcli validate``).
"""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import InputError, StructureError, ValidationFailed
from .argtypes import OutputPath


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("analyze", help="self-weight deformation of a design, partial structure or sequence",
                       description="Linear-elastic 3D frame analysis under self-weight. Prints the largest nodal "
                                   "translation (mm), where it occurs and whether the structure is feasible. "
                                   "Exit 0: feasible and within tolerance; 1: infeasible or over tolerance; "
                                   "2: unreadable input.")
    p.add_argument("design", metavar="DESIGN.json", help="a BarNetwork document (or a coop_assembly / extrusion file)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--elements", metavar="IDS", help="comma-separated bar ids of a partial structure, e.g. 0,3,5")
    which.add_argument("--sequence", metavar="PLAN.json",
                       help="a Plan document: analyse the partial structure after every step of its sequence")
    p.add_argument("--tolerance", type=float, default=0.005, metavar="M",
                   help="deformation tolerance in metres (default 0.005)")
    p.add_argument("--format", choices=("text", "json"), default="text", help="output format")
    p.add_argument("--plot", action=OutputPath, metavar="OUT.png",
                   help="with --sequence: draw the deformation history (matplotlib)")
    p.add_argument("--connectors", choices=("both", "either"), default="both",
                   help="both: a joint's connector exists once both its bars are built; either: once either "
                        "bar is (coop_assembly's reference convention)")
    p.set_defaults(func=run)


def _load_design(path: str):
    from ..importers import read_design

    try:
        return read_design(path)
    except ValidationFailed as e:
        first = e.findings[0].line(path) if e.findings else str(e)
        raise ValidationFailed(f"not a valid BarNetwork: {first}", findings=e.findings, where=path) from None


def _warn_units(net, path: str) -> None:
    """The validator's millimetre hint on stderr, so an analysis of a mm file read as metres is not trusted."""
    from ..validate import units_findings

    found = units_findings(net)
    if found:
        more = " (barcli validate lists them all)" if len(found) > 1 else ""
        print(f"barcli: warning: {found[0].line(path)}{more}", file=sys.stderr)


def _parse_ids(text: str, known: set[int]) -> list[int]:
    ids = []
    for k, part in enumerate(p.strip() for p in text.split(",")):
        if not part:
            continue
        try:
            i = int(part)
        except ValueError:
            raise InputError(f"--elements: {part!r} (item {k}) is not an integer bar id") from None
        if i not in known:
            raise StructureError(f"--elements: no bar with id {i} in the design")
        ids.append(i)
    if not ids:
        raise InputError("--elements: give at least one bar id, e.g. --elements 0,3,5")
    return ids


def _load_sequence(path: str, known: set[int]):
    """The plan's sequence (checked against the design's bar ids) and the plan."""
    from ..model import load_document

    plan = load_document(path, "Plan")
    seq = list(plan.sequence)
    if not seq:
        raise StructureError("plan has an empty sequence", where=f"{path}: $.data.sequence")
    seen = set()
    for k, i in enumerate(seq):
        if i not in known:
            raise StructureError(f"bar {i} is not in the design", where=f"{path}: $.data.sequence[{k}]")
        if i in seen:
            raise StructureError(f"bar {i} appears twice", where=f"{path}: $.data.sequence[{k}]")
        seen.add(i)
    return seq, plan


def _mm(x: float | None) -> str:
    return "-" if x is None else f"{x * 1e3:.4f} mm"


def _row(res, tol: float) -> dict:
    d = res.as_dict()
    d["within_tolerance"] = bool(res.feasible and res.max_displacement <= tol)
    return d


def run(args: argparse.Namespace) -> int:
    from .. import api

    if not (0 < args.tolerance < float("inf")):
        raise InputError(f"expected a length in metres > 0, got {args.tolerance:g}", where="--tolerance")
    if args.plot and not args.sequence:
        raise InputError("--plot draws a deformation history: use it with --sequence PLAN.json")
    net = _load_design(args.design)
    _warn_units(net, args.design)
    known = set(net.bar_ids)
    try:
        model = api.structural_model(net, connectors=args.connectors)
    except StructureError as e:
        raise StructureError(e.message, where=f"{args.design}: {e.where}" if e.where else args.design) from None
    tol = args.tolerance
    if args.sequence:
        seq, plan = _load_sequence(args.sequence, known)
        analysis = api.analyze_sequence(net, plan, connectors=args.connectors, model=model)
        fits = analysis.fit_ups
        steps = []
        for k, res in enumerate(analysis.steps):
            row = _row(res, tol)
            row["max_element"] = row.pop("element")   # bar where the maximum occurs
            row["fit_up_gap_m"] = fits[k].gap if fits[k] is not None else None   # m, at placement
            steps.append({"step": k, "element": seq[k], **row})
        ok = all(s["within_tolerance"] for s in steps)
        feas = [s for s in steps if s["feasible"]]
        worst = max(feas, key=lambda s: s["max_displacement_m"]) if feas else None
        out = {"design": args.design, "sequence": args.sequence, "tolerance_m": tol, "connectors": args.connectors,
               "n_steps": len(steps), "feasible": all(s["feasible"] for s in steps), "within_tolerance": ok,
               "worst_step": worst["step"] if worst else None,
               "max_displacement_m": worst["max_displacement_m"] if worst else None,
               "node": worst["node"] if worst else None, "element": worst["max_element"] if worst else None,
               "reason": next((f"step {s['step'] + 1}: {s['reason']}" for s in steps if not s["feasible"]), ""),
               "max_fit_up_gap_m": max((s["fit_up_gap_m"] for s in steps if s["fit_up_gap_m"] is not None),
                                       default=None),
               "steps": steps}
        if args.plot:
            _plot(args.plot, steps, tol, args.design)
        if args.format == "json":
            json.dump(out, sys.stdout, indent=1, allow_nan=False)
            sys.stdout.write("\n")
        else:
            for s in steps:
                status = "ok" if s["within_tolerance"] else ("INFEASIBLE: " + s["reason"] if not s["feasible"]
                                                             else "OVER TOLERANCE")
                print(f"step {s['step'] + 1:3d}  bar {s['element']:4d}  {_mm(s['max_displacement_m']):>12}"
                      f"  node {s['node'] if s['node'] is not None else '-'}  fit-up {_mm(s['fit_up_gap_m'])}"
                      f"  {status}")
            if worst:
                over = any(s["feasible"] and not s["within_tolerance"] for s in steps)
                print(f"worst: {_mm(worst['max_displacement_m'])} after step {worst['step'] + 1} (bar {worst['element']} "
                      f"built; at node {worst['node']} on bar {worst['max_element']}); tolerance {tol * 1e3:g} mm: "
                      f"{'EXCEEDED' if over else 'ok'}")
            bad = [s["step"] + 1 for s in steps if not s["feasible"]]
            if bad:
                first = next(s for s in steps if not s["feasible"])
                print(f"infeasible after step(s) {', '.join(map(str, bad))}; first: {first['reason']}")
        return 0 if ok else 1
    ids = _parse_ids(args.elements, known) if args.elements else sorted(known)
    res = api.analyze(net, ids, connectors=args.connectors, model=model)
    row = _row(res, tol)
    out = {"design": args.design, "elements": ids if args.elements else "all", "n_elements": len(ids),
           "tolerance_m": tol, "connectors": args.connectors, **row}
    if args.format == "json":
        json.dump(out, sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
    elif res.feasible:
        dn = f" (design node {res.design_node})" if res.design_node is not None else ""
        print(f"max deformation {_mm(res.max_displacement)} at node {res.node}{dn} on bar {res.element}; "
              f"tolerance {tol * 1e3:g} mm: {'ok' if row['within_tolerance'] else 'EXCEEDED'}")
    else:
        print(f"infeasible: {res.reason}")
    return 0 if row["within_tolerance"] else 1


def _plot(path: str, steps: list[dict], tol: float, title: str) -> None:
    """Deformation after each step, the tolerance and the unstable steps (barcli.export.plots); written atomically."""
    try:
        from ..export.plots import deformation_history_png

        deformation_history_png(path, [s["max_displacement_m"] if s["feasible"] else None for s in steps], tol,
                                title, infeasible=[s["step"] + 1 for s in steps if not s["feasible"]])
    except ImportError:
        raise InputError("--plot needs matplotlib (it comes with barcli: reinstall it, pip install .)") from None
