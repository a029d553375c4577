"""``barcli plan DESIGN.json --cell CELL.json|NAME [--request REQUEST.json] -o PLAN.json``."""

from __future__ import annotations

import argparse
import signal
import sys

from ..errors import InputError, RequestFieldError
from ..model import PlanRequest
from ..model.names import HEURISTIC_NAMES, PROCESS_NAMES
from .argtypes import OutputPath, request_default, request_number
from .statusline import StatusLine


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="find a construction sequence and robot motions",
                       description="Backward sequence-and-motion search: every partial structure within the "
                                   "deformation tolerance, every motion collision-free. Writes a Plan document; "
                                   "when no plan is found, writes the failure report and exits 1.")
    p.add_argument("design", metavar="DESIGN.json", help="BarNetwork document")
    p.add_argument("--cell", required=True, metavar="CELL.json|NAME", help="robot cell file or catalog name "
                   "(barcli robots list)")
    p.add_argument("--request", metavar="REQUEST.json", help="PlanRequest document; flags below override it")
    p.add_argument("-o", "--output", action=OutputPath, required=True, metavar="PLAN.json",
                   help="where to write the Plan (or the failure report)")
    # choices are the registries, read when the command line is: registered plug-ins are accepted and listed
    p.add_argument("--process", choices=PROCESS_NAMES,
                   help="assembly (gripper), extrusion (extruder) or a registered plug-in (default: the design's, "
                        f"else the --request file's, else {PlanRequest.model_fields['process'].default})")
    p.add_argument("--heuristic", choices=HEURISTIC_NAMES,
                   help=f"order to try elements in {request_default('heuristic')}")
    p.add_argument("--tolerance", type=request_number("tolerance", "a length in metres"), metavar="M",
                   help=f"deformation tolerance of every partial structure {request_default('tolerance', 'm')}")
    p.add_argument("--seed", type=request_number("seed", "a whole number"), metavar="N",
                   help=f"random seed; the same seed gives the same plan {request_default('seed')}")
    p.add_argument("--time-limit", type=request_number("time_limit", "a time in seconds"), metavar="S",
                   help=f"whole search {request_default('time_limit', 's')}")
    p.add_argument("--max-backtracks", type=request_number("max_backtracks", "a whole number"), metavar="N",
                   help=f"give up after this many backtracks {request_default('max_backtracks')}")
    p.add_argument("--compensate", action="store_true",
                   help="place each element where the sagged partial structure before it has moved its contacts "
                        "(rigid least-squares fit; extrusion: from the displaced start node), not at its design "
                        "pose (request compensate_deflection)")
    p.add_argument("--no-motion", action="store_true",
                   help="sequence + stiffness + IK/collision of the primitive end poses only, no trajectories")
    p.add_argument("--reproducible", action="store_true",
                   help="zero the wall-clock figures in statistics, so the same input and seed give a "
                        "byte-identical file (everything else already is)")
    p.add_argument("--progress", action="store_true", help="show progress even when not on a terminal")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    _register_portfolio(p)
    p.set_defaults(func=run)


def _register_portfolio(p: argparse.ArgumentParser) -> None:
    from ..batch.portfolio import DEFAULT_PORTFOLIO, portfolio_help
    from .argtypes import whole_number

    g = p.add_argument_group("portfolio on a Dask cluster (any of these races planner configurations; "
                             "the first that solves wins, the rest are cancelled)")
    g.add_argument("--workers", type=whole_number("a number of worker processes"), metavar="N",
                   help="worker processes of an embedded Dask LocalCluster (default: the cores)")
    g.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786")
    g.add_argument("--portfolio", metavar="NAME", help=f"one of: {portfolio_help()} (default: {DEFAULT_PORTFOLIO}). "
                   "Each member sets the heuristic and seed; with --reproducible all run and the first "
                   "solved in this order wins")


class ProgressLine:
    """The search's progress on one status line (elements placed, states, backtracks, time, ETA)."""

    def __init__(self, enabled: bool) -> None:
        self.line = StatusLine(enabled, tty_interval=0.1, log_interval=2.0)

    def __call__(self, p) -> None:
        if not self.line.enabled or (p.phase != "motion" and not self.line.due()):
            return
        if p.phase == "stiffplan":
            text = f"stiffplan heuristic: {p.placed}/{p.total} elements ordered, {p.elapsed:.1f} s"
        elif p.phase == "motion":
            text = (f"sequence found ({p.states_expanded} states, {p.backtracks} backtracks); planning transit/"
                    f"transfer motions, {p.elapsed:.1f} s")
        else:
            eta = ""
            if p.placed:
                eta = f", ETA ~{p.elapsed / p.placed * (p.total - p.placed):.0f} s"
            text = (f"search: {p.placed}/{p.total} elements placed, {p.states_expanded} states, "
                    f"{p.backtracks} backtracks, {p.elapsed:.1f} s{eta}")
        self.line.show(text)

    def done(self) -> None:
        self.line.clear()


# request field -> the flag that sets it, so an error names what the user typed
FLAGS = {"process": "--process", "heuristic": "--heuristic", "tolerance": "--tolerance", "seed": "--seed",
         "time_limit": "--time-limit", "max_backtracks": "--max-backtracks", "motion": "--no-motion"}


def build_request(args: argparse.Namespace, design=None):
    """The PlanRequest of ``--request`` with the flags applied (``barcli.api.load_request``)."""
    from .. import api

    overrides = {field: getattr(args, flag[2:].replace("-", "_")) for field, flag in FLAGS.items()
                 if field != "motion" and getattr(args, flag[2:].replace("-", "_")) is not None}
    if args.no_motion:
        overrides["motion"] = False
    if getattr(args, "compensate", False):
        overrides["compensate_deflection"] = True
    try:
        return api.load_request(args.request, design, **overrides)
    except RequestFieldError as e:
        if overrides.get(e.field) is not None:
            raise InputError(e.detail, where=FLAGS[e.field]) from None
        raise InputError(e.message, where=args.request or "request") from None


def run(args: argparse.Namespace) -> int:
    from .. import api
    from ..model import save_document

    build_request(args)  # flag errors first, before reading the design
    if (args.workers is not None or args.portfolio) and not args.scheduler:
        from ..batch.cluster import start_worker_processes

        start_worker_processes()  # the local cluster's workers import barcli while the design loads
    network = api.load_design(args.design)
    request = build_request(args, network)
    if args.workers is not None or args.scheduler or args.portfolio:
        from .plan_portfolio import run_portfolio

        return run_portfolio(args, network, request)
    show = (sys.stderr.isatty() or args.progress) and not args.quiet
    progress = ProgressLine(show)
    stop = {"flag": False}

    def on_sigint(signum, frame):  # first Ctrl-C: stop cleanly and write the partial report
        if stop["flag"]:
            raise KeyboardInterrupt
        stop["flag"] = True

    old = signal.signal(signal.SIGINT, on_sigint)
    try:
        plan = api.plan(network, args.cell, request, progress=progress, should_stop=lambda: stop["flag"],
                        design_name=api.plan_reference(args.design, args.output),
                        cell_name=api.cell_reference(args.cell, args.output))
    finally:
        signal.signal(signal.SIGINT, old)
        progress.done()
    if args.reproducible:
        plan.statistics.wall_time = 0.0
        plan.statistics.time_in = {k: 0.0 for k in plan.statistics.time_in}
    save_document(plan, args.output)
    s = plan.statistics
    if plan.status == "solved":
        worst = max((st.max_deformation or 0.0) for st in plan.steps) if plan.steps else 0.0
        cyc = f", cycle time {plan.total_cycle_time / 60:.1f} min" if plan.total_cycle_time else ""
        print(f"wrote {args.output}: {len(plan.sequence)} elements, worst deformation {worst * 1e3:.2f} mm "
              f"(tolerance {request.tolerance * 1e3:.2f} mm){cyc}; {s.wall_time:.1f} s, {s.states_expanded} states, "
              f"{s.backtracks} backtracks, {s.fea_checks} FEA checks")
        return 0
    rep = plan.report
    print(f"barcli: no plan found ({rep.reason if rep else plan.status}); report written to {args.output}",
          file=sys.stderr)
    if rep and rep.unplaceable_elements:
        for e, why in list(rep.unplaceable_elements.items())[:10]:
            print(f"  element {e}: {why}", file=sys.stderr)
    if rep and rep.deepest_sequence:
        print(f"  deepest partial sequence: the last {len(rep.deepest_sequence)} elements "
              f"{rep.deepest_sequence} could be removed", file=sys.stderr)
    return 130 if plan.status == "interrupted" else 1
