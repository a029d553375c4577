"""``barcli check PLAN.json [--design DESIGN.json] [--cell CELL]``: independent re-verification of a plan.

``--design`` and ``--cell`` default to the ones the plan records; given ones must have the
content the plan recorded (``design_sha256``, ``cell_sha256``). Exit 0 when the plan is sound,
1 with one line per problem (step, element, action, time, the colliding bodies or the exceeded
limit), 2 when a file cannot be read or is not the plan's design or cell.
"""

from __future__ import annotations

import argparse
import json
import sys

from .argtypes import positive


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check", help="re-verify a plan independently of the planner",
                       description="Check that every element is built once, primitives join, joint / velocity / "
                                   "acceleration limits hold, every motion keeps the contact rule of its phase "
                                   "(clearance, insertion contact, nozzle tip; re-checked finer than the planner, "
                                   "exact distances, held bar attached) and every partial structure is within the "
                                   "deformation tolerance.")
    p.add_argument("plan", metavar="PLAN.json")
    p.add_argument("--design", default=None, metavar="DESIGN.json",
                   help="the plan's design (default: the file the plan names)")
    p.add_argument("--cell", default=None, metavar="CELL.json|NAME",
                   help="the plan's cell (default: the catalog name or file the plan names)")
    p.add_argument("--tolerance", type=positive, default=None, metavar="M",
                   help="deformation tolerance, metres (default: the plan's)")
    p.add_argument("--resolution", type=positive, default=None, metavar="M",
                   help="TCP / held-bar travel between collision checks, metres (default 0.005, at most half "
                        "the planner's when the plan records it in meta.collision_resolution)")
    p.add_argument("--angle-step", type=positive, default=None, metavar="RAD",
                   help="joint motion between collision checks, radians (default 0.5 deg)")
    p.add_argument("--no-collisions", action="store_true", help="skip the collision re-check")
    p.add_argument("--format", choices=("text", "json"), default="text", help="output format")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import api

    plan = api.load_plan(args.plan)
    report = api.check(plan, args.design, args.cell, tolerance=args.tolerance, resolution=args.resolution,
                       angle_step=args.angle_step, collisions=not args.no_collisions, plan_path=args.plan)
    if args.format == "json":
        json.dump({"plan": args.plan, **report.as_dict()}, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0 if report.ok else 1
    for prob in report.problems:
        print(f"{args.plan}: {prob.line()}", file=sys.stderr)
    summary = (f"{len(plan.steps)} steps, {report.configurations_checked} configurations and "
               f"{report.segments_checked} segments collision-checked, {report.structures_analysed} partial "
               f"structures analysed (max {report.max_deformation * 1000:.3f} mm), "
               + (f"max fit-up gap {report.max_fit_up_gap * 1000:.3f} mm at step {report.max_fit_up_gap_step + 1}, "
                  if report.max_fit_up_gap is not None else "")
               + (f"max displacement of a built bar within 0.2 m of the robot "
                  f"{report.max_displacement_near_robot * 1000:.3f} mm at step "
                  f"{report.max_displacement_near_robot_step + 1}, "
                  if report.max_displacement_near_robot is not None else "")
               + (f"min clearance {report.min_clearance * 1000:.3f} mm at step {report.min_clearance_step + 1} "
                  f"(rule: {report.contact_rule['clearance'] * 1000:g} mm"
                  + ("" if report.contact_rule.get("recorded") else ", the default: the plan records none") + "), "
                  if report.min_clearance is not None else "")
               + f"{report.seconds:.1f} s")
    if report.skipped:
        summary += "; skipped: " + ", ".join(report.skipped)
    if report.ok:
        print(f"{args.plan}: sound: {summary}")
        return 0
    print(f"{args.plan}: NOT sound: {len(report.problems)} problem(s); {summary}", file=sys.stderr)
    return 1
