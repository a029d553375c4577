"""``barcli export {trajectories,rapid,timing,3dm} PLAN.json ...``: robot programs and files from a plan.

- ``trajectories PLAN -o DIR``: one compas_fab ``JointTrajectory`` JSON per element and primitive.
- ``rapid PLAN [--cell CELL] -o DIR [--controller irc5|omnicore] [--speed-factor F]``: ABB RAPID
  (main module + one module per element), read back and compared with the plan after writing.
- ``timing PLAN [--cell CELL] -o PLAN_TIMED.json``: the plan with timed trajectories and cycle times.
- ``3dm PLAN [--design DESIGN] -o build.3dm``: Rhino file of the build (``barcli.export.rhino``).

``--cell`` defaults to the cell the plan records; a given one must have the plan's
``cell_sha256`` (else one error line, exit 2; see ``barcli.api.plan_cell``).
"""

from __future__ import annotations

import argparse
import sys

from .argtypes import OutputPath, non_negative_seconds, number, request_default, request_number, whole_number

SPEED_FACTOR = request_number("speed_factor", "a speed factor")  # the request's range, (0, 1]
MM_PER_S = number("a TCP speed in mm/s", minimum=0.0, exclusive_minimum=True, scale=1e-3)  # -> m/s


def _timing_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speed-factor", type=SPEED_FACTOR, default=None,
                   help="fraction of the robot's joint speeds (accelerations scale with its square); "
                        f"re-times the plan; without it, the --request file's {request_default('speed_factor')}")
    p.add_argument("--linear-speed", type=MM_PER_S, default=None, metavar="MM/S",
                   help="TCP speed of approach / retreat motions, mm/s; without it, the --request file's "
                        f"{request_default('linear_speed', 'mm/s', 1e3)}")
    p.add_argument("--extrusion-speed", type=MM_PER_S, default=None, metavar="MM/S",
                   help="TCP speed while extruding, mm/s; without it, the --request file's "
                        f"{request_default('extrusion_speed', 'mm/s', 1e3)}")
    p.add_argument("--request", metavar="REQUEST.json", default=None,
                   help="PlanRequest with speed_factor, linear_speed, extrusion_speed, dwell, confirm_each_element")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write JSON trajectories, ABB RAPID, a timed plan or a 3dm file",
                       description="Turn a plan into robot programs and files.")
    ex = p.add_subparsers(dest="export_kind", metavar="KIND")

    t = ex.add_parser("trajectories", help="compas_fab JSON trajectories, one per element and primitive")
    t.add_argument("plan", metavar="PLAN.json")
    t.add_argument("-o", "--output", action=OutputPath, directory=True, required=True, metavar="DIR",
                   help="folder for the trajectory files and manifest.json (created if missing)")
    t.add_argument("--cell", default=None, help="cell (catalog name or file) for exact joint types "
                   "(default: the plan's, when found)")
    t.set_defaults(func=run_trajectories)

    r = ex.add_parser("rapid", help="ABB RAPID modules for IRC5 (.mod) or OmniCore (.modx)",
                      description="Write a main module and one module per element (or block), loaded with "
                                  "Load \\Dynamic / late-bound call / UnLoad; see barcli.export.rapid for the "
                                  "controller folder layout.")
    r.add_argument("plan", metavar="PLAN.json")
    r.add_argument("--cell", default=None, help="robot cell: catalog name or cell.json (default: the plan's)")
    r.add_argument("-o", "--output", action=OutputPath, directory=True, required=True, metavar="DIR",
                   help="folder for the RAPID modules (created if missing)")
    r.add_argument("--controller", choices=("irc5", "omnicore"), default="irc5",
                   help="IRC5 (.mod files) or OmniCore (.modx)")
    _timing_args(r)
    r.add_argument("--elements-per-module", type=whole_number("a whole number of elements"), default=1,
                   metavar="N", help="elements in each loaded module")
    r.add_argument("--program-dir", default=None, metavar="HOME:/barcli/NAME/",
                   help="controller folder of the element modules (default HOME:/barcli/<plan design>/)")
    r.add_argument("--dwell", type=non_negative_seconds, default=None, metavar="S",
                   help=f"glue dwell before the gripper opens, s {request_default('dwell', 's')}")
    r.add_argument("--confirm", action="store_true", help="operator confirmation (TPReadFK) before each element")
    r.add_argument("--signal", default=None, metavar="NAME",
                   help="digital output of the gripper / extruder (default: the cell's)")
    r.set_defaults(func=run_rapid)

    tm = ex.add_parser("timing", help="the plan with timed trajectories and cycle times")
    tm.add_argument("plan", metavar="PLAN.json")
    tm.add_argument("--cell", default=None, help="robot cell: catalog name or cell.json (default: the plan's)")
    tm.add_argument("-o", "--output", action=OutputPath, required=True, metavar="PLAN_TIMED.json",
                    may_replace=("plan",), help="the timed Plan to write (may be PLAN.json itself)")
    _timing_args(tm)
    tm.set_defaults(func=run_timing)

    d = ex.add_parser("3dm", help="Rhino .3dm of the build (bars by step, robot poses)")
    d.add_argument("plan", metavar="PLAN.json")
    d.add_argument("--design", default=None, metavar="DESIGN.json",
                   help="the plan's design (default: the file the plan names)")
    d.add_argument("-o", "--output", action=OutputPath, required=True, metavar="build.3dm",
                   help="Rhino file to write")
    d.add_argument("--cell", default=None, help="cell for TCP paths by forward kinematics (when the plan has none; "
                   "default: the plan's, when found)")
    d.set_defaults(func=run_3dm)

    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


# ----------------------------------------------------------------------------------------- helpers

def _load_plan(path: str):
    from ..model import Plan, load_document

    plan = load_document(path, "Plan")
    assert isinstance(plan, Plan)
    return plan


def _request(args: argparse.Namespace):
    from ..model import PlanRequest, load_document

    req = load_document(args.request, "PlanRequest") if getattr(args, "request", None) else PlanRequest()
    upd = {}
    if getattr(args, "speed_factor", None) is not None:
        upd["speed_factor"] = args.speed_factor
    for key in ("linear_speed", "extrusion_speed"):
        if getattr(args, key, None) is not None:
            upd[key] = getattr(args, key)
    if getattr(args, "dwell", None) is not None:
        upd["dwell"] = args.dwell
    if getattr(args, "confirm", False):
        upd["confirm_each_element"] = True
    return req.model_copy(update=upd) if upd else req


def is_timed(plan) -> bool:
    """True when every trajectory of two or more points has strictly increasing times."""
    for step in plan.steps:
        for act in step.actions:
            tr = act.trajectory
            if tr is None or len(tr.points) < 2:
                continue
            ts = [p.time_from_start.seconds for p in tr.points]
            if any(b <= a for a, b in zip(ts[:-1], ts[1:])):
                return False
    return True


def _timed(plan, cell, request, force: bool):
    from ..export.timing import time_parameterize_plan
    from ..robot import RobotKinematics

    if not force and is_timed(plan) and plan.total_cycle_time is not None:
        return plan, False
    kin = RobotKinematics.from_cell(cell)
    return time_parameterize_plan(plan, kin, request), True


# ---------------------------------------------------------------------------------------- commands

def run_trajectories(args: argparse.Namespace) -> int:
    from ..export.trajectories import PRISMATIC, REVOLUTE, write_trajectories

    from .. import api

    plan = _load_plan(args.plan)
    types = None
    cell = api.plan_cell(plan, args.cell, args.plan, required=False)
    if cell is not None:
        from ..robot import RobotKinematics

        kin = RobotKinematics.from_cell(cell)
        kinds = dict(zip(kin.joint_names, kin.flange_chain.kinds))
        names = next((list(a.trajectory.joint_names) for s in plan.steps for a in s.actions
                      if a.trajectory is not None), list(kin.joint_names))
        types = [PRISMATIC if kinds.get(n) == "prismatic" else REVOLUTE for n in names]
    paths = write_trajectories(plan, args.output, types)
    print(f"wrote {len(paths) - 1} trajectory files and manifest.json to {args.output}")
    return 0


def run_timing(args: argparse.Namespace) -> int:
    from .. import api
    from ..model import save_document

    plan = _load_plan(args.plan)
    timed, _ = _timed(plan, api.plan_cell(plan, args.cell, args.plan), _request(args), force=True)
    timed = api.rebase_plan(timed, args.plan, args.output)  # its design / cell files resolve from the new place
    save_document(timed, args.output)
    print(f"wrote {args.output}: {len(timed.steps)} steps, total cycle time {timed.total_cycle_time:.1f} s")
    return 0


def run_rapid(args: argparse.Namespace) -> int:
    import re

    from ..errors import ExportError
    from .. import api
    from ..export.rapid_parse import compare_with_plan, read_program

    plan = _load_plan(args.plan)
    cell = api.plan_cell(plan, args.cell, args.plan)
    assert cell is not None
    request = _request(args)
    force = any(getattr(args, k) is not None for k in ("speed_factor", "linear_speed", "extrusion_speed", "request"))
    timed, retimed = _timed(plan, cell, request, force=force)
    name = re.sub(r"[^A-Za-z0-9_]+", "_", (plan.design or "plan").rsplit("/", 1)[-1].removesuffix(".json"))[:40]
    paths = api.export_rapid(timed, args.output, cell, request, controller=args.controller,
                             program_dir=args.program_dir or f"HOME:/barcli/{name}/",
                             elements_per_module=args.elements_per_module, dwell=request.dwell,
                             confirm_each_element=request.confirm_each_element, signal=args.signal)
    back = compare_with_plan(read_program(args.output), timed, cell.track.joint_name if cell.track else None)
    if not back.within():
        raise ExportError(f"RAPID read back differs from the plan: {back.max_robot_deg:.2g} deg, "
                          f"{back.max_track_mm:.2g} mm, {back.max_time_s:.2g} s", where=args.output)
    total = timed.total_cycle_time
    print(f"wrote {len(paths)} modules to {args.output} ({args.controller}, "
          f"{'re-timed' if retimed else 'plan timing'}, cycle time "
          + (f"{total:.1f} s" if total is not None else "?") + ")")
    print(f"read back {back.actions} motions, {back.points} points: max error {back.max_robot_deg:.1e} deg, "
          f"{back.max_track_mm:.1e} mm, {back.max_time_s:.1e} s")
    return 0


def run_3dm(args: argparse.Namespace) -> int:
    from ..errors import ExportError
    from ..model import BarNetwork

    try:
        from ..export.rhino import write_3dm
    except ImportError as e:
        raise ExportError(f"3dm export is not available in this build ({e})") from None
    from .. import api
    from ..export.render import load_plan_and_design

    if args.design is not None:
        api.plan_design(args.plan, args.design)  # a given design must be the plan's (one line, exit 2)
    plan, net, _ = load_plan_and_design(args.plan, args.design)
    assert isinstance(net, BarNetwork)
    cell = api.plan_cell(plan, args.cell, args.plan, required=False)
    write_3dm(plan, net, args.output, cell)
    print(f"wrote {args.output}", file=sys.stdout)
    return 0
