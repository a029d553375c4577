"""barcli as a library: load documents, plan, check, analyse and export from Python.

The CLI, ``barcli watch`` and ``bench/`` call these functions; so can scripts, schedulers
(Dask workers) and servers. Every function takes documents (pydantic models) or what loads
them (a path, a parsed JSON dict, a catalog name) and returns documents or plain results;
errors are :class:`barcli.errors.BarcliError` subclasses.

>>> from barcli import api
>>> design = api.load_design("examples/tet_arch.json")
>>> plan = api.plan(design, "abb_irb4600_40_255_track", {"motion": False})
>>> plan.status, len(plan.sequence)
('solved', 21)
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Union

from .errors import InputError, RequestFieldError, ValidationFailed
from .model import BarNetwork, Plan, PlanRequest, RobotCell

PathLike = Union[str, "os.PathLike[str]"]
DesignLike = Union[BarNetwork, PathLike, dict]
CellLike = Union[RobotCell, PathLike, dict]
RequestLike = Union[PlanRequest, PathLike, dict, None]

__all__ = ["load_design", "load_cell", "load_request", "load_plan", "plan", "check", "analyze",
           "analyze_sequence", "SequenceAnalysis", "structural_model", "export_rapid", "cell_hash",
           "plan_reference", "cell_reference", "rebase_plan", "plan_cell", "plan_design", "matching_cells",
           "process_tool_findings"]


def _load(src: Any, kind: str, where: str):
    """A document of ``kind`` from a model, a parsed JSON value or a path."""
    from .model import load_document
    from .model.documents import parse_document

    if isinstance(src, (str, os.PathLike)):
        return load_document(src, kind)
    if isinstance(src, dict):
        return parse_document(src, kind, where=where)[1]
    raise InputError(f"expected a {kind} document, a path or a parsed JSON object, not {type(src).__name__}",
                     where=where)


def load_design(src: DesignLike, validate: bool = True) -> BarNetwork:
    """The design as a validated BarNetwork (mm converted to m); semantic errors raise ValidationFailed."""
    net = src if isinstance(src, BarNetwork) else _load(src, "BarNetwork", "design")
    if validate:
        from .validate import validate_network

        errors = [f for f in validate_network(net) if f.severity == "error"]
        if errors:
            raise ValidationFailed(f"{len(errors)} error(s) in the design; fix them first (barcli validate)",
                                   findings=errors, where=str(src) if isinstance(src, (str, os.PathLike))
                                   else "design")
    return net


def load_cell(src: CellLike) -> RobotCell:
    """A robot cell from the catalog (``barcli robots list``), a cell file, or a parsed cell document."""
    from .robot import load_cell as _load_cell

    if isinstance(src, RobotCell):
        return src
    if isinstance(src, dict):
        return _load(src, "RobotCell", "cell")
    return _load_cell(src)


def load_request(src: RequestLike = None, design: Optional[BarNetwork] = None, **overrides: Any) -> PlanRequest:
    """A PlanRequest from a model, dict or file, with ``overrides`` applied; the process defaults to the design's.

    A bad value raises :class:`RequestFieldError` naming the field and what was expected.
    """
    from pydantic import ValidationError

    from .model.messages import plain_message

    if src is None:
        base: dict = {}
    elif isinstance(src, PlanRequest):
        base = src.model_dump()
    else:
        base = _load(src, "PlanRequest", "request").model_dump() if not isinstance(src, dict) else dict(src)
    explicit = src is not None and (not isinstance(src, dict) or "process" in src)
    if not explicit and "process" not in overrides and design is not None and design.process:
        base["process"] = design.process
    base.update({k: v for k, v in overrides.items() if v is not None})
    try:
        return PlanRequest.model_validate(base)
    except ValidationError as e:
        err = e.errors(include_url=False)[0]
        loc = [str(x) for x in err["loc"]]
        field = PlanRequest.model_fields.get(loc[0]) if loc else None
        annotation = field.annotation if field is not None and len(loc) == 1 else None
        raise RequestFieldError(".".join(loc) or "request", plain_message(err, annotation),
                                where="request") from None


def load_plan(src: Union[Plan, PathLike, dict]) -> Plan:
    """A Plan document from a model, dict or file."""
    return src if isinstance(src, Plan) else _load(src, "Plan", "plan")


def cell_hash(cell: RobotCell) -> str:
    """Content hash of a cell that does not depend on where its files lie.

    The cell document with every file it names (URDF, SRDF, mesh shapes) replaced by the sha256
    of that file's bytes: the same catalog cell hashes the same in any checkout or install, and
    an edited URDF or mesh changes the hash. This is what a plan records as ``cell_sha256``.
    """
    import hashlib

    from .model import Mesh, to_document

    def by_content(path: Optional[str]) -> Optional[str]:
        if path and Path(path).is_absolute() and Path(path).is_file():
            return "sha256:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()
        return path

    def shape(s: Any) -> Any:
        return s.model_copy(update={"path": by_content(s.path)}) if isinstance(s, Mesh) else s

    robot = cell.robot.model_copy(update={"urdf": by_content(cell.robot.urdf), "srdf": by_content(cell.robot.srdf)})
    tool = cell.tool.model_copy(update={"collision": [shape(s) for s in cell.tool.collision]})
    doc = to_document(cell.model_copy(update={"robot": robot, "tool": tool,
                                              "obstacles": [shape(s) for s in cell.obstacles]}))
    if doc["data"]["tool"].get("nozzle_tip") is None:  # a field added later: cells without one hash as before
        doc["data"]["tool"].pop("nozzle_tip", None)
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _is_cell_file(ref: str) -> bool:
    """The rule of :func:`barcli.robot.load_cell`: ``.json`` or an existing file is a path, else a catalog name."""
    return ref.endswith(".json") or Path(ref).is_file()


def plan_reference(path: PathLike, plan_path: Optional[PathLike] = None) -> str:
    """How a plan names a file it was made from: relative to the plan's folder, with ``/``.

    So a plan and its inputs can move together and the plan works from any working directory;
    absolute when the two share no folder but the file-system root (or another drive); as given
    without ``plan_path``.
    """
    if plan_path is None:
        return str(path)
    target, base = Path(path).resolve(), Path(plan_path).resolve().parent
    try:
        common = Path(os.path.commonpath([target, base]))
    except ValueError:  # Windows: another drive
        return target.as_posix()
    if common == Path(common.anchor):
        return target.as_posix()
    return Path(os.path.relpath(target, base)).as_posix()


def cell_reference(cell: PathLike, plan_path: Optional[PathLike] = None) -> str:
    """How a plan names its cell: a catalog name as given (``barcli robots show`` resolves it), a
    cell file by :func:`plan_reference`."""
    ref = str(cell)
    return plan_reference(ref, plan_path) if _is_cell_file(ref) else ref


def rebase_plan(plan: Plan, plan_path: PathLike, new_path: PathLike) -> Plan:
    """The plan with its design and cell file references re-expressed for a copy written to
    ``new_path`` (catalog names and references that do not resolve stay as they are)."""
    upd = {}
    for field in ("design", "cell"):
        ref = getattr(plan, field)
        if not ref or (field == "cell" and not _is_cell_file(ref)):
            continue
        found = _beside_plan(ref, Path(plan_path))
        if found is not None:
            upd[field] = plan_reference(found, new_path)
    return plan.model_copy(update=upd) if upd else plan


def _plan_and_path(plan: Union[Plan, PathLike, dict], plan_path: Optional[PathLike]) -> tuple[Plan, Optional[Path]]:
    if plan_path is None and isinstance(plan, (str, os.PathLike)):
        plan_path = plan
    return load_plan(plan), (Path(plan_path) if plan_path is not None else None)


def _beside_plan(ref: str, plan_path: Optional[Path]) -> Optional[Path]:
    """The file a plan's reference names: relative to the plan's folder, then to the working directory."""
    p = Path(ref)
    cands = [p] if p.is_absolute() else ([plan_path.parent / p] if plan_path is not None else []) + [p]
    return next((c for c in cands if c.is_file()), None)


def _where(plan_path: Optional[Path], field: str) -> str:
    return f"{plan_path}: $.data.{field}" if plan_path is not None else f"plan: $.data.{field}"


def plan_cell(plan: Union[Plan, PathLike, dict], cell: Optional[CellLike] = None,
              plan_path: Optional[PathLike] = None, required: bool = True) -> Optional[RobotCell]:
    """The cell to use with a plan: ``cell`` if given, else the one the plan names.

    The plan's cell is a catalog name or a file (beside the plan, then in the working directory).
    A cell whose :func:`cell_hash` differs from the plan's ``cell_sha256`` raises InputError
    (exit 2): one line instead of a finding per motion. Plans without a hash (older files) take
    any given cell. ``required=False`` returns None when no cell is given and the plan's cannot
    be found.
    """
    p, ppath = _plan_and_path(plan, plan_path)
    if cell is None:
        if not p.cell:
            if not required:
                return None
            raise InputError("the plan names no cell: give --cell CELL.json|NAME", where=_where(ppath, "cell"))
        found = _beside_plan(p.cell, ppath) if _is_cell_file(p.cell) else None
        try:
            robot_cell = load_cell(found if found is not None else p.cell)
        except InputError as e:
            if not required:
                return None
            raise InputError(f"the plan's cell {p.cell!r} cannot be loaded ({e.message}): give --cell CELL.json|NAME",
                             where=_where(ppath, "cell")) from None
    else:
        robot_cell = load_cell(cell)
    if p.cell_sha256 and cell_hash(robot_cell) != p.cell_sha256:
        if cell is None:
            msg = (f"the plan's cell {p.cell} has changed since the plan was made (content sha256 "
                   f"{cell_hash(robot_cell)[:12]}, the plan's {p.cell_sha256[:12]}): re-plan in it")
        else:
            given = str(cell) if isinstance(cell, (str, os.PathLike)) else (robot_cell.name or "the given cell")
            msg = (f"--cell {given} is not the cell the plan was made for ({p.cell or '?'}): its content sha256 "
                   f"{cell_hash(robot_cell)[:12]} differs from the plan's {p.cell_sha256[:12]}; omit --cell to "
                   f"use the plan's cell, or re-plan in this one")
        raise InputError(msg, where=_where(ppath, "cell_sha256"))
    return robot_cell


def plan_design(plan: Union[Plan, PathLike, dict], design: Optional[DesignLike] = None,
                plan_path: Optional[PathLike] = None) -> BarNetwork:
    """The design of a plan: ``design`` if given, else the file the plan names (beside the plan,
    then in the working directory); one whose content differs from ``design_sha256`` raises InputError."""
    from .model import content_hash

    p, ppath = _plan_and_path(plan, plan_path)
    if design is None:
        if not p.design:
            raise InputError("the plan names no design: give --design DESIGN.json", where=_where(ppath, "design"))
        found = _beside_plan(p.design, ppath)
        if found is None:
            raise InputError(f"the plan's design {p.design!r} is neither beside the plan nor in the working "
                             "directory: give --design DESIGN.json", where=_where(ppath, "design"))
        design = found
        given = None
    else:
        given = design
    net = load_design(design, validate=False)
    if p.design_sha256 and content_hash(net) != p.design_sha256:
        if given is None:
            msg = f"the plan's design {p.design} has changed since the plan was made: re-plan it"
        else:
            name = str(given) if isinstance(given, (str, os.PathLike)) else (net.name or "the given design")
            msg = (f"--design {name} is not the design the plan was made for ({p.design or '?'}): its content "
                   "differs; omit --design to use the plan's design, or re-plan this one")
        raise InputError(msg, where=_where(ppath, "design_sha256"))
    return net


def matching_cells(tool_kind: str, near: str = "") -> list[str]:
    """Catalog cells whose tool is ``tool_kind``; only the variants of ``near``'s robot when it has one."""
    from .robot.catalog import list_cells

    try:
        entries = [e for e in list_cells() if e.tool == tool_kind]
    except InputError:
        return []
    base = near.partition("/")[0]
    if base and _is_cell_file(near):  # a catalog cell file given by path: its folder names the robot
        base = Path(near).resolve().parent.name
    same = [e.name for e in entries if e.name.partition("/")[0] == base]
    return same or [e.name for e in entries]


def process_tool_findings(process: Optional[str], cell: RobotCell, cell_ref: str = "",
                          subject: str = "design", path: str = "$.data.process") -> list:
    """A finding when the cell's tool cannot do ``process``, naming the catalog cells that can."""
    from .motion import PROCESSES
    from .validate import validate_process_tool

    declared = PROCESSES.get(process or "")
    need = declared.tool_kind if declared is not None else None
    alternatives = matching_cells(need, cell_ref) if need and need != cell.tool.kind else []
    return validate_process_tool(process, need, cell, cell_ref or cell.name, alternatives, subject=subject, path=path)


def plan(design: DesignLike, cell: CellLike, request: RequestLike = None,
         progress: Optional[Callable[[Any], None]] = None, should_stop: Optional[Callable[[], bool]] = None,
         timed: bool = True, design_name: str = "", cell_name: str = "") -> Plan:
    """Plan the construction of ``design`` in ``cell``: sequence, motions, (``timed``) timing, and the
    TCP path of every Cartesian action (``Action.tcp_path``, barcli.export.tcp).

    Returns a Plan whose ``status`` is ``solved``, or ``failed``/``interrupted`` with a report;
    ``progress`` receives :class:`barcli.search.planner.Progress` updates, ``should_stop()``
    true ends the search cleanly (the partial report is returned). A cell whose tool cannot do
    the request's process (assembly: gripper, extrusion: extruder) raises ValidationFailed
    (exit 1) before any work. The plan records ``design_name``/``cell_name`` (default: the
    paths or catalog name as given; see :func:`plan_reference`) and their content hashes, and
    each step's ``fit_up_gap`` (m, :mod:`barcli.fea.fitup`) and ``max_displacement_near_robot``
    (m, :mod:`barcli.export.nearby`).
    """
    from .export.fitup import from_node, record_fit_up
    from .fea import StructuralModel
    from .model import content_hash
    from .motion import MotionPlanner
    from .search.planner import plan_construction

    network = load_design(design)
    robot_cell = load_cell(cell)
    req = request if isinstance(request, PlanRequest) else load_request(request, network)
    if not design_name:
        design_name = str(design) if isinstance(design, (str, os.PathLike)) else (network.name or "")
    if not cell_name:
        cell_name = str(cell) if isinstance(cell, (str, os.PathLike)) else (robot_cell.name or "")
    label = str(cell) if isinstance(cell, (str, os.PathLike)) else cell_name
    subject = (f"design {design if isinstance(design, (str, os.PathLike)) else network.name or ''}".rstrip()
               if req.process == network.process else "the request's process")
    mismatch = process_tool_findings(req.process, robot_cell, label, subject=subject)
    if mismatch:
        raise ValidationFailed(mismatch[0].message)
    structure = StructuralModel.from_network(network)
    placement = None
    if req.compensate_deflection:
        from .fea import Compensations

        placement = Compensations(structure, network, from_node=from_node(req.process))
    with MotionPlanner(robot_cell, network, req, seed=req.seed, structure=structure, placement=placement) as motion:
        result = plan_construction(network, req, structure, motion=motion, progress=progress,
                                   should_stop=should_stop, design_name=design_name, cell_name=cell_name)
        result = record_fit_up(result, network, structure)
        if result.status == "solved" and req.motion:
            from .export.nearby import record_displacements_near_robot

            result = record_displacements_near_robot(result, network, motion.world, motion.kin, structure,
                                                     motion.resolution, motion.angle_step, motion.poses)
        if timed and result.status == "solved" and req.motion:
            from .export.timing import time_parameterize_plan

            result = time_parameterize_plan(result, motion.kin, req)  # fills the TCP paths of what it writes
        elif result.status == "solved":
            from .export.tcp import add_tcp_paths

            result = add_tcp_paths(result, motion.kin)
    return result.model_copy(update={"design_sha256": content_hash(network),
                                     "cell_sha256": cell_hash(robot_cell), "request_sha256": content_hash(req)})


def check(plan: Union[Plan, PathLike, dict], design: Optional[DesignLike] = None,
          cell: Optional[CellLike] = None, tolerance: Optional[float] = None,
          resolution: Optional[float] = None, angle_step: Optional[float] = None, collisions: bool = True,
          plan_path: Optional[PathLike] = None):
    """Re-verify a plan independently of the planner; returns a :class:`barcli.export.check.CheckReport`.

    ``design`` and ``cell`` default to the ones the plan names (:func:`plan_design`,
    :func:`plan_cell`; ``plan_path`` locates them when ``plan`` is a document, not a path);
    given ones must match the plan's content hashes. ``tolerance`` m, ``resolution`` m of TCP /
    held-bar travel between collision checks, ``angle_step`` rad.
    """
    from .export.check import check_plan

    p, ppath = _plan_and_path(plan, plan_path)
    net = plan_design(p, design, ppath)
    robot_cell = plan_cell(p, cell, ppath)
    return check_plan(p, net, robot_cell, tolerance=tolerance,
                      resolution=resolution, angle_step=angle_step, collisions=collisions)


def structural_model(design: DesignLike, connectors: str = "both"):
    """The :class:`barcli.fea.StructuralModel` of a design (what :func:`analyze` and :func:`analyze_sequence`
    solve; give it to them as ``model`` to reuse it). ``connectors``: "both" (a joint's connector exists
    once both its bars are built) or "either". An unusable design raises StructureError."""
    from .fea import StructuralModel

    return StructuralModel.from_network(load_design(design, validate=False), connectors=connectors)


def _known_ids(net: BarNetwork, ids: Sequence[int], where: str) -> None:
    unknown = sorted(set(ids) - set(net.bar_ids))
    if unknown:
        raise InputError(f"no bar {unknown[0]} in the design (bars: {min(net.bar_ids)}..{max(net.bar_ids)})",
                         where=where)


def analyze(design: DesignLike, elements: Optional[Sequence[int]] = None, connectors: str = "both",
            model: Any = None):
    """Self-weight deformation of the structure made of ``elements`` (default: all bars).

    Returns a :class:`barcli.fea.model.FEAResult` (``max_displacement`` m, ``node``,
    ``element``, ``feasible``, ``reason``, ``displacements`` per mesh node). ``model``: the design's
    :func:`structural_model` to reuse (default: a new one with ``connectors``).
    """
    net = load_design(design, validate=False)
    ids = list(elements) if elements is not None else list(net.bar_ids)
    _known_ids(net, ids, "elements")
    return (model if model is not None else structural_model(net, connectors)).analyze(ids)


@dataclass(frozen=True)
class SequenceAnalysis:
    """A construction sequence analysed step by step: ``steps[k]`` the self-weight deformation
    (:class:`barcli.fea.model.FEAResult`) once its first k + 1 elements stand, ``fit_ups[k]`` the fit-up
    (:class:`barcli.fea.FitUp`, None where the structure before it is infeasible) of element k placed
    onto the first k."""

    sequence: list
    steps: list
    fit_ups: list


def analyze_sequence(design: DesignLike, plan: Union[Plan, PathLike, dict], connectors: str = "both",
                     model: Any = None) -> SequenceAnalysis:
    """Deformation after every step of the plan's sequence and the fit-up of every step.

    The fit-up follows the plan's process as it declares itself (``Process.from_node``: an element
    built from a node, extrusion, from the node its traced phase starts at). ``model``: the design's
    :func:`structural_model` to reuse (default: a new one with ``connectors``).
    """
    from .export.fitup import from_node, start_nodes
    from .fea import fit_up_history

    net = load_design(design, validate=False)
    p = load_plan(plan)
    seq = [int(b) for b in p.sequence]
    _known_ids(net, seq, "sequence")
    if len(set(seq)) != len(seq):
        raise InputError("the plan's sequence names a bar twice", where="sequence")
    model = model if model is not None else structural_model(net, connectors)
    fits = fit_up_history(model, net, seq, from_node=from_node(p.process), start_nodes=start_nodes(p))
    return SequenceAnalysis(sequence=seq, steps=model.history(seq), fit_ups=fits)


def export_rapid(plan: Union[Plan, PathLike, dict], out_dir: PathLike, cell: Optional[CellLike] = None,
                 request: RequestLike = None, retime: bool = False, **options: Any) -> list[Path]:
    """Write ABB RAPID modules of a plan to ``out_dir`` and return their paths.

    The plan is time-parameterised first when it carries no timing (or ``retime``), with the
    speeds of ``request``; ``cell`` defaults to the plan's (:func:`plan_cell`). ``options`` are :class:`barcli.export.rapid.RapidOptions` fields.
    """
    from .export.rapid import RapidOptions, write_rapid
    from .export.timing import time_parameterize_plan
    from .robot import RobotKinematics

    p, ppath = _plan_and_path(plan, None)
    robot_cell = plan_cell(p, cell, ppath)
    assert robot_cell is not None
    req = load_request(request) if not isinstance(request, PlanRequest) else request
    if retime or p.total_cycle_time is None:
        p = time_parameterize_plan(p, RobotKinematics.from_cell(robot_cell), req)
    return [Path(x) for x in write_rapid(p, robot_cell, out_dir, RapidOptions(**options))]
