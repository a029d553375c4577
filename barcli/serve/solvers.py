"""What each Hops endpoint computes, on plain values (runs in a worker process).

Each function takes the decoded component inputs (documents already resolved to a
:class:`Source`) and returns the component's outputs by name: numbers, text, lists, lines as
((x, y, z), (x, y, z)) and polylines as lists of points, in the design's units (deformations
in metres). Errors are :class:`barcli.errors.BarcliError` with barcli's one-line message.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional

from ..errors import InputError, ValidationFailed
from ..model.names import HEURISTIC_NAMES, PROCESS_NAMES

UNIT_SCALE = {"m": 1.0, "mm": 1e-3}  # design unit -> metres


@dataclass(frozen=True)
class Source:
    """A document input: parsed JSON (``json``), a file inside --workdir (``path``), a catalog name
    (``name``), a cell the server loaded (``model``: for cluster workers), or for validate text
    that is not JSON (``unreadable``, ``value`` the message)."""

    kind: str
    value: Any
    label: str  # how messages and the plan name it

    def document(self) -> Any:
        """The parsed JSON value (a file is read with barcli's size cap and one-line errors)."""
        from ..model.documents import read_json

        return self.value if self.kind == "json" else read_json(self.value)

    def load(self, what: str, workdir: Optional[str] = None):
        """The document (BarNetwork, RobotCell or Plan per ``what``) this source holds."""
        from .. import api

        if what == "RobotCell":
            return _load_cell(self, workdir)
        if what == "BarNetwork":
            return api.load_design(self.value, validate=False)
        return api.load_plan(self.value)


def _load_cell(src: Source, workdir: Optional[str]):
    from .. import api
    from ..model.documents import parse_document
    from ..robot.catalog import resolve_cell_paths

    if src.kind == "model":  # loaded by the server (a cell file sent to a cluster worker)
        return src.value
    if src.kind != "json":
        return api.load_cell(src.value)
    cell = parse_document(src.value, "RobotCell", where="Cell")[1]
    # paths inside a pasted cell resolve against --workdir and may not leave it; without a
    # workdir every path reference is refused (an empty folder holds nothing)
    folder = Path(workdir) if workdir else Path("/nonexistent-barcli-serve-folder")
    root = "$.data" if "dtype" in src.value else "$"
    return resolve_cell_paths(cell, folder, "Cell", root)


def design_units(src: Source) -> str:
    """The units the design document is written in ("m" or "mm"); loaded designs are in metres."""
    doc = src.document()
    data = doc.get("data", doc) if isinstance(doc, dict) else {}
    units = data.get("units", "m") if isinstance(data, dict) else "m"
    return units if units in UNIT_SCALE else "m"


def _design(src: Source, validate: bool = True):
    from .. import api

    return api.load_design(src.value, validate=validate)


# --------------------------------------------------------------------------------------------
# /barcli/validate
# --------------------------------------------------------------------------------------------

def validate(Design: Source, Cell: Optional[Source] = None, workdir: Optional[str] = None, **_: Any) -> dict:
    """Schema and semantic findings of a design (and a cell): Valid, Errors, Warnings."""
    from ..model.documents import parse_document
    from ..validate import validate_document

    errors: list[str] = []
    warnings: list[str] = []

    def collect(findings, prefix):
        for f in findings:
            (errors if f.severity == "error" else warnings).append(prefix + f.line())

    try:
        if Design.kind == "unreadable":
            return {"Valid": False, "Errors": [Design.value], "Warnings": []}
        kind, model = parse_document(Design.document(), "BarNetwork", where="Design")
        collect(validate_document(kind, model), "")
    except ValidationFailed as e:
        collect(e.findings, "")
    if Cell is not None:
        try:
            cell = _load_cell(Cell, workdir)
            collect(validate_document("RobotCell", cell), "Cell: ")
        except ValidationFailed as e:
            collect(e.findings, "Cell: ")
        except InputError as e:
            errors.append(f"Cell: {e}")
    return {"Valid": not errors, "Errors": errors, "Warnings": warnings}


# --------------------------------------------------------------------------------------------
# /barcli/network
# --------------------------------------------------------------------------------------------

def _gh_bridge():
    """gh_bridge as this install ships it (the wheel's copy, or a checkout's)."""
    from ..gh_bridge_home import import_gh_bridge

    return import_gh_bridge()


def network(Bars: list, Radius: list, Grounded: Optional[list] = None, GroundHeight: Optional[float] = None,
            Process: Optional[str] = None, Units: Optional[str] = None, **_: Any) -> dict:
    """gh_bridge's Bar Network Export on Hops lines: Design (BarNetwork JSON) and Joints (contact lines)."""
    if Units not in (None, "m", "mm"):
        raise InputError(f"must be m or mm, got {Units!r}", where="Units")
    _gh_bridge()
    from gh_bridge.network import ExportInputError, export_bar_network

    try:
        doc = export_bar_network(Bars, Radius if len(Radius) != 1 else Radius[0], grounded=Grounded or None,
                                 ground_height=GroundHeight, process=Process or "assembly", units=Units or "m")
    except ExportInputError as e:
        raise InputError(str(e), where="network") from None
    joints = [(tuple(j["points"][0]["data"]), tuple(j["points"][1]["data"])) for j in doc["data"]["joints"]]
    return {"Design": json.dumps(doc, indent=1) + "\n", "Joints": joints}


# --------------------------------------------------------------------------------------------
# /barcli/analyze
# --------------------------------------------------------------------------------------------

def analyze(Design: Source, Elements: Optional[list] = None, Scale: Optional[float] = None, **_: Any) -> dict:
    """Self-weight deformation: MaxDeformation (m), Node, Feasible, Reason, Displaced (bars moved by Scale x u)."""
    import numpy as np

    from .. import api
    from ..fea import StructuralModel

    net = _design(Design, validate=False)
    ids = list(Elements) if Elements else list(net.bar_ids)
    scale = 100.0 if Scale is None else float(Scale)
    result = api.analyze(net, ids)  # checks the ids, one line per unknown bar
    displaced = []
    if result.feasible:
        model = StructuralModel.from_network(net)
        full = model.analyze(ids, full=True)
        u = np.asarray(full.displacements)[:, :3]
        pts = model.mesh.points
        s = UNIT_SCALE[design_units(Design)]
        for bar in net.bars:
            if bar.id not in set(ids):
                continue
            ends = []
            for p in (bar.axis.start, bar.axis.end):
                n = int(np.argmin(np.einsum("ij,ij->i", pts - np.asarray(p), pts - np.asarray(p))))
                d = u[n] if np.all(np.isfinite(u[n])) else np.zeros(3)
                ends.append(tuple(float(c) / s for c in np.asarray(p) + scale * d))
            displaced.append(tuple(ends))
    node = result.design_node if result.design_node is not None else result.node
    return {"MaxDeformation": float(result.max_displacement) if math.isfinite(result.max_displacement) else -1.0,
            "Node": int(node), "Feasible": bool(result.feasible), "Reason": result.reason or "",
            "Displaced": displaced}


# --------------------------------------------------------------------------------------------
# /barcli/plan
# --------------------------------------------------------------------------------------------

class _OptionsParser(argparse.ArgumentParser):
    def error(self, message: str):  # never exit the worker: one line back to the component
        raise InputError(message, where="Options")


def _options_parser() -> argparse.ArgumentParser:
    p = _OptionsParser(prog="Options", add_help=False, exit_on_error=False)
    p.add_argument("--process", choices=PROCESS_NAMES)  # the registries: plug-ins are accepted
    p.add_argument("--heuristic", choices=HEURISTIC_NAMES)
    p.add_argument("--tolerance")
    p.add_argument("--seed")
    p.add_argument("--time-limit")
    p.add_argument("--max-backtracks")
    p.add_argument("--no-motion", action="store_true")
    p.add_argument("--reproducible", action="store_true")
    return p


OPTION_FLAGS = ("--process", "--heuristic", "--tolerance M", "--seed N", "--time-limit S", "--max-backtracks N",
                "--no-motion", "--reproducible")


def parse_options(text: Optional[str]) -> tuple[dict, bool]:
    """``barcli plan`` flags in ``text`` -> (PlanRequest overrides, reproducible); one-line errors naming the flag."""
    if not text or not text.strip():
        return {}, False
    try:
        argv = shlex.split(text)
    except ValueError as e:
        raise InputError(f"cannot split {text!r}: {e}", where="Options") from None
    try:
        ns, rest = _options_parser().parse_known_args(argv)
    except argparse.ArgumentError as e:
        raise InputError(str(e), where="Options") from None
    if rest:
        raise InputError(f"unknown flag {rest[0]!r}; allowed: {', '.join(OPTION_FLAGS)}", where="Options")
    out: dict = {}

    def num(flag, value, cast, positive):
        try:
            v = cast(value)
        except ValueError:
            raise InputError(f"{flag}: expected a number, got {value!r}", where="Options") from None
        if not math.isfinite(v) or (positive and v <= 0) or v < 0:
            raise InputError(f"{flag}: must be a finite number {'> 0' if positive else '>= 0'}, got {value!r}",
                             where="Options")
        return v

    if ns.process:
        out["process"] = ns.process
    if ns.heuristic:
        out["heuristic"] = ns.heuristic
    if ns.tolerance is not None:
        out["tolerance"] = num("--tolerance", ns.tolerance, float, True)
    if ns.seed is not None:
        out["seed"] = int(num("--seed", ns.seed, int, False))
    if ns.time_limit is not None:
        out["time_limit"] = num("--time-limit", ns.time_limit, float, True)
    if ns.max_backtracks is not None:
        out["max_backtracks"] = int(num("--max-backtracks", ns.max_backtracks, int, False))
    if ns.no_motion:
        out["motion"] = False
    return out, bool(ns.reproducible)


def plan(Design: Source, Cell: Source, Options: Optional[str] = None, NoMotion: Optional[bool] = None,
         workdir: Optional[str] = None, should_stop: Callable[[], bool] = lambda: False,
         progress: Optional[Callable[[str], None]] = None, time_limit: Optional[float] = None, **_: Any) -> dict:
    """Plan the design in the cell: Plan (JSON), Status, Sequence, Deformation (m), TcpPaths, Report."""
    from .. import api
    from ..model import dumps_document

    overrides, reproducible = parse_options(Options)
    if NoMotion:
        overrides["motion"] = False
    net = _design(Design)
    cell = _load_cell(Cell, workdir)
    if time_limit is not None:
        overrides["time_limit"] = min(float(overrides.get("time_limit", time_limit)), float(time_limit))
    request = api.load_request(None, net, **overrides)

    def on_progress(p) -> None:
        if progress is not None:
            progress(f"{p.phase}: {p.placed}/{p.total} elements, {p.states_expanded} states, "
                     f"{p.backtracks} backtracks, {p.elapsed:.1f} s")

    result = api.plan(net, cell, request, progress=on_progress, should_stop=should_stop,
                      design_name=Design.label, cell_name=Cell.label if Cell.kind == "name" else (cell.name or "cell"))
    if reproducible:
        result.statistics.wall_time = 0.0
        result.statistics.time_in = {k: 0.0 for k in result.statistics.time_in}
    s = UNIT_SCALE[design_units(Design)]
    paths = [[tuple(c / s for c in p) for p in a.tcp_path] for st in result.steps for a in st.actions
             if a.tcp_path]
    report = "" if result.status == "solved" or result.report is None else \
        json.dumps(result.report.model_dump(mode="json"), indent=1)
    warnings = []
    if result.status != "solved":
        reason = result.report.reason if result.report else result.status
        warnings.append(f"no plan found ({result.status}): {reason}")
    return {"Plan": dumps_document(result), "Status": result.status, "Sequence": list(result.sequence),
            "Deformation": [float(st.max_deformation or 0.0) for st in result.steps], "TcpPaths": paths,
            "Report": report, "_warnings": warnings,
            "_design_sha256": result.design_sha256}  # the server finds the plan's design by it (plan_view)


# --------------------------------------------------------------------------------------------
# /barcli/plan_view
# --------------------------------------------------------------------------------------------

def plan_fields(plan: Source) -> tuple[str, Optional[str]]:
    """What a plan document records about its design: (``design`` name or file, ``design_sha256``)."""
    doc = plan.document()
    data = doc.get("data", doc) if isinstance(doc, dict) else {}
    data = data if isinstance(data, dict) else {}
    ref, sha = data.get("design"), data.get("design_sha256")
    return (ref if isinstance(ref, str) else ""), (sha if isinstance(sha, str) and sha else None)


def _plans_design(Plan: Source, candidates: list, workdir: Optional[str]) -> tuple[Source, Any]:
    """The design a plan names, from ``candidates`` (designs this server planned with the same content
    hash, files in --workdir the plan names): the first whose content is the plan's; else an InputError
    telling the user to connect Design."""
    from ..errors import BarcliError
    from ..model import content_hash

    ref, sha = plan_fields(Plan)
    changed = []
    for cand in candidates:
        try:
            net = _design(cand, validate=False)
        except BarcliError:
            continue
        if sha is None or content_hash(net) == sha:
            return cand, net
        changed.append(cand.label or "a design")
    name = repr(ref) if ref else "(unnamed)"
    if changed:
        why = f"its design {changed[0]} in the server's --workdir has changed since the plan was made"
    elif not ref and not sha:
        why = "the plan names no design"
    elif workdir is None:
        why = (f"its design {name} is not one this server planned, and without barcli serve --workdir DIR "
               "no file is looked up")
    else:
        why = f"its design {name} is neither a file in the server's --workdir nor one this server planned"
    raise InputError(f"connect Design (the design the plan was made for): the plan holds only bar ids and {why}",
                     where="Design")


def plan_view(Plan: Source, Step: Optional[int] = None, Time: Optional[float] = None,
              Design: Optional[Source] = None, PlanDesigns: Optional[list] = None, workdir: Optional[str] = None,
              **_: Any) -> dict:
    """gh_bridge's Plan Import on a plan: Built (bars up to Step, in order), Order, joint values at Time.

    Without ``Design`` the bars come from the design the plan names (``PlanDesigns``: the server's
    candidates, see :func:`barcli.serve.server.plan_design_candidates`), checked against the plan's
    ``design_sha256``; none found is an InputError asking to connect Design, never an empty Built."""
    _gh_bridge()
    from gh_bridge.plan_view import PlanReadError, PlanView

    from ..model import to_document

    plan_doc = to_document(Plan.load("Plan"))
    given = Design is not None
    if given:
        net = _design(Design, validate=False)
    else:
        Design, net = _plans_design(Plan, list(PlanDesigns or []), workdir)
    net_doc = to_document(net)
    units = design_units(Design)  # the loaded design is in metres; lines go back in its own units
    try:
        view = PlanView(plan_doc, where="Plan", network=net_doc, network_where="Design")
    except PlanReadError as e:
        raise InputError(str(e)) from None
    n = view.n_steps
    step = n - 1 if Step is None else int(Step)
    if n and not -1 <= step < n:
        raise InputError(f"step {step} out of range -1..{n - 1} (the plan has {n} steps)", where="Step")
    built = view.built_after_step(step) if n else []
    missing = [e for e in built if e not in view.bar_lines]
    if missing:
        source = "" if given else f" (found {Design.label or 'by the plan'})"
        raise InputError(f"the design{source} has no bar {missing[0]} the plan builds"
                         f"{f' (and {len(missing) - 1} more)' if len(missing) > 1 else ''}: connect the Design "
                         "the plan was made for", where="Design")
    s = UNIT_SCALE[units]
    lines = [tuple(tuple(c / s for c in p) for p in view.bar_lines[e]) for e in built]
    warnings = list(view.notes)
    joints = view.joint_values_at(0.0 if Time is None else float(Time))
    return {"Built": lines, "Order": list(built), "JointNames": list(joints), "JointValues": list(joints.values()),
            "TotalTime": float(view.total_time), "_warnings": warnings}


SOLVERS = {"validate": validate, "network": network, "analyze": analyze, "plan": plan, "plan_view": plan_view}

__all__ = ["OPTION_FLAGS", "SOLVERS", "Source", "analyze", "network", "parse_options", "plan", "plan_fields",
           "plan_view", "validate"]
