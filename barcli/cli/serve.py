"""``barcli serve``: barcli's components for Grasshopper's Hops, over HTTP."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys

from .argtypes import positive_seconds, whole_number

HELP = """\
Grasshopper (Rhino 8) in three steps, nothing to install in Rhino:
  1. start the server here:      barcli serve            (Ctrl-C stops it)
  2. in Grasshopper, drop a Hops component (Params > Util > Hops)
  3. right-click it > Path..., type a URL below, e.g. http://127.0.0.1:5000/barcli/plan
     The component builds its inputs and outputs from the server's description.

Components (inputs -> outputs; text inputs take the document's JSON text, or with --workdir
a file path inside DIR; geometry comes back in the design's units, deformations in m):
  /barcli/validate   Design, Cell (optional: catalog name or RobotCell JSON)
                     -> Valid, Errors (each with its JSON path), Warnings
  /barcli/network    Bars (lines), Radius (one or one per bar), Grounded (optional, per bar),
                     GroundHeight (optional), Process (assembly|extrusion), Units (m|mm)
                     -> Design (BarNetwork JSON), Joints (lines between contact points)
  /barcli/analyze    Design, Elements (optional bar ids), Scale (default 100)
                     -> MaxDeformation (m), Node, Feasible, Reason, Displaced (lines)
  /barcli/plan       Design, Cell, Options (barcli plan flags), NoMotion
                     -> Plan (JSON), Status, Sequence, Deformation (m per step), TcpPaths
                        (polylines), Report (failure report JSON)
  /barcli/plan_view  Plan, Step (default last), Time (s), Design (optional: default the design
                     the plan names, in DIR or planned by this server)
                     -> Built (lines in order), Order, JointNames, JointValues, TotalTime

Plans that take longer than --wait come back with Status "running (job ID, ...)": solve the
component again with the same inputs (recompute, or a Timer) to poll until it is solved.
A client that disconnects while waiting cancels its plan. Plans run on --workers local
processes, or with --scheduler on the workers of a Dask cluster (barcli batch's).
Any --host other than 127.0.0.1 needs --token; Hops sends it when you set it as the API key
(header RhinoComputeKey), other clients may send Authorization: Bearer TOKEN.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="serve barcli to Grasshopper's Hops component (HTTP)",
                       description="Start a Hops server: validate, network, analyze, plan and plan_view as "
                                   "Grasshopper components.", epilog=HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; others need --token)")
    p.add_argument("--port", type=whole_number("a port", 0), default=5000, help="port (default 5000; 0: any free)")
    p.add_argument("--workdir", metavar="DIR", help="text inputs may name files inside DIR (nothing outside it)")
    p.add_argument("--token", metavar="TOKEN", help="required on every request (default: $BARCLI_SERVE_TOKEN)")
    p.add_argument("--workers", type=whole_number("a number of worker processes"), metavar="N",
                   default=max(1, min(4, (os.cpu_count() or 2) - 1)),
                   help="plans solved at once, each in its own process (default: CPUs - 1, between 1 and 4; "
                        "%(default)s here)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="plans run on this Dask scheduler's workers (barcli batch's cluster, e.g. "
                        "tcp://10.0.0.5:8786); validate, network, analyze and plan_view stay local")
    p.add_argument("--wait", type=positive_seconds, default=20.0, metavar="S",
                   help="a plan request waits this long before answering with its job id (default 20 s; "
                        "keep it under Hops's HTTP timeout, 100 s by default)")
    p.add_argument("--time-limit", type=positive_seconds, default=600.0, metavar="S",
                   help="longest plan, seconds (default 600)")
    p.add_argument("--quick-limit", type=positive_seconds, default=60.0, metavar="S",
                   help="longest validate/network/analyze/plan_view solve, seconds (default 60)")
    p.add_argument("--quiet", action="store_true", help="no request log")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import logging

    from ..serve import ServeConfig, make_server

    token = args.token or os.environ.get("BARCLI_SERVE_TOKEN") or None
    config = ServeConfig(host=args.host, port=args.port, workdir=args.workdir, token=token, workers=args.workers,
                         wait=args.wait, time_limit=args.time_limit, quick_limit=args.quick_limit)
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(message)s",
                        stream=sys.stderr)
    config.check()  # refuse unsafe settings before connecting to any cluster
    with contextlib.ExitStack() as stack:
        backend, where = None, f"{config.workers} worker(s)"
        if args.scheduler:
            from ..batch.cluster import connect, worker_count
            from ..serve.jobs import DaskBackend

            client = stack.enter_context(connect(scheduler=args.scheduler))
            backend = DaskBackend(client)
            where = f"plans on the Dask scheduler {args.scheduler} ({worker_count(client)} worker thread(s))"
        try:
            server = make_server(config, plan_backend=backend)
        except OSError as e:
            from ..errors import InputError

            raise InputError(f"cannot listen on {args.host}:{args.port}: {e.strerror or e}", where="--port") \
                from None
        print(f"barcli serve: Hops components at {server.url}/barcli/<validate|network|analyze|plan|plan_view> "
              f"({where}{', token required' if token else ''}"
              f"{', workdir ' + config.workdir if config.workdir else ''}); Ctrl-C stops", file=sys.stderr,
              flush=True)
        try:
            server.serve_forever(poll_interval=0.2)
        except KeyboardInterrupt:
            print("barcli serve: stopped", file=sys.stderr)
        finally:
            server.server_close()
    return 0
