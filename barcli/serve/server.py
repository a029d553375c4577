"""The HTTP side of ``barcli serve``: routes, token, body limit, waiting, disconnects.

Built on the standard library's ``ThreadingHTTPServer`` rather than ghhops-server's own
server, which (1.5.5) checks no token, reads bodies of any size, answers Grasshopper's
``POST <folder>/solve`` only for top-level URIs, reads only branch ``"{0}"`` and puts Python
tracebacks in the component's balloon. The wire format (descriptions, encodings) is still
ghhops-server's, see :mod:`barcli.serve.hops`.

Routes: ``GET /`` (and ``GET /barcli``) list the components; ``GET /barcli/<name>`` describes
one; ``GET /barcli/jobs`` lists the plan jobs kept (id, state, progress); ``POST /barcli/<name>`` solves it; ``POST /barcli/solve`` and ``POST /solve`` with
``{"pointer": "<name>"}`` are what the Hops component really sends (it posts to the URL's
folder + ``solve`` with the last URL segment as pointer).
"""

from __future__ import annotations

import hmac
import json
import logging
import select
import socket
import threading
import time
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any, Optional

from ..errors import BarcliError, InputError
from .components import DOCUMENT_INPUTS, components
from .hops import Component, decode_inputs, dumps, encode_outputs, error_line, hops_error
from .jobs import JobFailed, JobManager, request_key
from .solvers import Source

MAX_BODY_BYTES = 64 * 2**20
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
log = logging.getLogger("barcli.serve")


@dataclass
class ServeConfig:
    """How the server runs: address, token, workdir, pool size and time limits (s)."""

    host: str = "127.0.0.1"
    port: int = 5000
    workdir: Optional[str] = None
    token: Optional[str] = None
    workers: int = 2
    wait: float = 20.0          # a plan request waits this long before answering with its job id
    time_limit: float = 600.0   # any plan job is stopped after this
    quick_limit: float = 60.0   # validate, network, analyze, plan_view
    max_body: int = MAX_BODY_BYTES

    def check(self) -> None:
        """Refuse unsafe or impossible settings with a one-line error."""
        if self.host not in LOCAL_HOSTS and not self.token:
            raise InputError(f"binding {self.host} exposes the server to the network: give --token TOKEN "
                             "(Hops sends it as RhinoComputeKey) or bind 127.0.0.1", where="--host")
        if self.workdir is not None:
            p = Path(self.workdir)
            if not p.is_dir():
                raise InputError("not a folder", where=f"--workdir {self.workdir}")
            self.workdir = str(p.resolve())
        if self.workers < 1:
            raise InputError("must be at least 1", where="--workers")


class _Reply(Exception):
    """Answer the request now with this status and Hops payload."""

    def __init__(self, status: int, payload: Any, close: bool = False) -> None:
        super().__init__(status)
        self.status, self.payload, self.close = status, payload, close


def _is_catalog_name(text: str) -> bool:
    from ..robot.catalog import list_cells

    try:
        return text in {e.name for e in list_cells()}
    except BarcliError:
        return False


def resolve_document(text: str, name: str, workdir: Optional[str]) -> Source:
    """A document input as given: JSON text, a catalog cell name, or a file inside ``workdir`` (else refused)."""
    from ..model.documents import parse_json_bytes

    t = text.strip()
    if not t:
        raise InputError("is empty: connect the document's JSON text", where=name)
    if t[0] in "{[":
        return Source("json", parse_json_bytes(t.encode("utf-8"), name), "")
    if name == "Cell" and _is_catalog_name(t):
        return Source("name", t, t)
    if workdir is None:
        what = "JSON text or a catalog cell name" if name == "Cell" else "JSON text"
        raise InputError(f"{t[:60]!r} is not {what}; file paths need barcli serve --workdir DIR", where=name)
    root = Path(workdir)
    try:
        p = (root / t).resolve()
        p.relative_to(root)
    except (ValueError, OSError):
        raise InputError(f"path {t!r} is outside the server's --workdir {workdir}: refused", where=name) from None
    if not p.is_file():
        raise InputError(f"no such file {t!r} in the server's --workdir", where=name)
    return Source("path", str(p), t)


def plan_design_candidates(plan: Source, workdir: Optional[str], planned: Any = ()) -> list[Source]:
    """Where the design a plan names may be, for plan_view without Design: the Design inputs of plan
    jobs this server ran whose plan has the same ``design_sha256`` (``planned``: (sha, Source) pairs,
    newest first), then the file the plan's ``design`` names, beside the plan (a plan file in --workdir)
    and in --workdir itself (``<name>.json`` too for a bare name), never outside --workdir nor without one.
    The solver keeps the first whose content hash is the plan's."""
    from .solvers import plan_fields

    try:
        ref, sha = plan_fields(plan)
    except BarcliError:
        return []  # the solver reports the unreadable plan
    out = [src for s, src in planned if sha is not None and s == sha]
    if workdir is None or not ref:
        return out
    root = Path(workdir)
    names = [ref] + ([ref + ".json"] if not Path(ref).suffix else [])
    folders = ([Path(plan.value).parent] if plan.kind == "path" else []) + [root]
    seen = set()
    for folder in folders:
        for name in names:
            try:
                p = (folder / name).resolve()
                p.relative_to(root)
                if p in seen or not p.is_file():
                    continue
            except (ValueError, OSError):
                continue
            seen.add(p)
            out.append(Source("path", str(p), name))
    return out


RHINO_UNITS = {"Meters": "m", "Millimeters": "mm"}


def _units_of(payload: Any) -> str:
    """The drawing's units from the ``modelunits`` Hops sends (the Rhino document's); "m" when absent."""
    units = payload.get("modelunits") if isinstance(payload, dict) else None
    if units in (None, "", "None"):
        return "m"
    if units not in RHINO_UNITS:
        raise InputError(f"the Rhino document is in {units}: set Units to m or mm (barcli designs are in one of them)",
                         where="Units")
    return RHINO_UNITS[units]


def _client_gone(sock: socket.socket) -> bool:
    """True when the peer closed the connection (readable with nothing to read)."""
    try:
        readable, _, _ = select.select([sock], [], [], 0)
        if not readable:
            return False
        return sock.recv(1, socket.MSG_PEEK) == b""
    except (OSError, ValueError):
        return True


class BarcliHopsServer(ThreadingHTTPServer):
    """A Hops server for barcli's components (one thread per connection, solves in worker processes)."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, config: ServeConfig, jobs: Optional[JobManager] = None, plan_backend: Any = None) -> None:
        config.check()
        self.config = config
        self.components = {c.uri: c for c in components()}
        self.jobs = jobs or JobManager(config.workers, plan_backend=plan_backend)
        self.stats = {"requests": 0, "errors": 0}
        self._stats_lock = threading.Lock()
        super().__init__((config.host, config.port), _Handler)
        warm = getattr(self.jobs.backend, "warm", None)
        if warm is not None:
            threading.Thread(target=warm, name="barcli-warm", daemon=True).start()

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://{host}:{port}"

    def component_for(self, path: str, payload: Any = None) -> Component:
        """The component a POST path (and, for ``.../solve``, its pointer) names."""
        if path.rstrip("/") in ("/solve", "/barcli/solve"):
            pointer = payload.get("pointer") if isinstance(payload, dict) else None
            if not isinstance(pointer, str) or not pointer:
                raise _Reply(400, hops_error('a solve request to /solve needs "pointer": the component name, '
                                             'e.g. "plan"'))
            name = pointer.rstrip("/").rsplit("/", 1)[-1]
            path = f"/barcli/{name}"
        comp = self.components.get(path.rstrip("/"))
        if comp is None:
            raise _Reply(404, hops_error(f"no barcli component at {path}; components: "
                                         + ", ".join(sorted(self.components))))
        return comp

    def planned_designs(self) -> list[tuple[str, Source]]:
        """(design_sha256, Design input) of the plan jobs this server keeps, newest first."""
        out = []
        for job in reversed(list(self.jobs.jobs.values())):
            design = job.kwargs.get("Design") if job.solver == "plan" and job.state == "done" else None
            sha = job.outputs.get("_design_sha256") if isinstance(job.outputs, dict) else None
            if isinstance(design, Source) and sha:
                out.append((sha, design))
        return out

    def server_close(self) -> None:
        self.jobs.shutdown()
        super().server_close()


class _Handler(BaseHTTPRequestHandler):
    server: BarcliHopsServer
    protocol_version = "HTTP/1.1"
    server_version = "barcli-serve"

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - BaseHTTPRequestHandler's name
        log.info("%s %s", self.address_string(), format % args)

    # -- plumbing --------------------------------------------------------------------------
    def _send(self, status: int, payload: Any, close: bool = False) -> None:
        body = dumps(payload)
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        if close:
            self.send_header("Connection", "close")
            self.close_connection = True
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)
        if status >= 400:
            with self.server._stats_lock:
                self.server.stats["errors"] += 1

    def _check_token(self) -> None:
        token = self.server.config.token
        if not token:
            return
        given = self.headers.get("RhinoComputeKey")
        auth = self.headers.get("Authorization", "")
        if given is None and auth.lower().startswith("bearer "):
            given = auth[7:].strip()
        if given is None or not hmac.compare_digest(given.encode("utf-8"), token.encode("utf-8")):
            raise _Reply(401, hops_error("barcli serve: missing or wrong token; set it as the Hops API key "
                                         "(sent as RhinoComputeKey) or send Authorization: Bearer TOKEN"), close=True)

    def _read_json(self) -> Any:
        if self.headers.get("Transfer-Encoding", "").lower() == "chunked":
            raise _Reply(411, hops_error("chunked bodies are not accepted: send Content-Length"), close=True)
        length = self.headers.get("Content-Length")
        try:
            n = int(length) if length is not None else -1
        except ValueError:
            n = -1
        if n < 0:
            raise _Reply(411, hops_error("a solve request needs a Content-Length header"), close=True)
        limit = self.server.config.max_body
        if n > limit:
            raise _Reply(413, hops_error(f"request body of {n:,} bytes is over the server's limit of "
                                         f"{limit // 2**20} MiB"), close=True)
        raw = self.rfile.read(n)
        try:
            return json.loads(raw.decode("utf-8-sig"))
        except (UnicodeDecodeError, ValueError) as e:
            raise _Reply(400, hops_error(f"request body is not JSON: {e}")) from None

    def _handle(self, fn) -> None:
        with self.server._stats_lock:
            self.server.stats["requests"] += 1
        try:
            self._check_token()
            fn()
        except _Reply as r:
            self._send(r.status, r.payload, r.close)
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True
        except Exception as e:  # noqa: BLE001 - one line to the component, the server keeps serving
            log.exception("internal error")
            try:
                self._send(500, hops_error(f"barcli serve: internal error: {type(e).__name__}: {e}"))
            except OSError:
                self.close_connection = True

    # -- methods ---------------------------------------------------------------------------
    def do_HEAD(self) -> None:
        self._handle(lambda: self._send(200, {}))

    def do_GET(self) -> None:
        self._handle(self._get)

    def do_POST(self) -> None:
        self._handle(self._post)

    def _get(self) -> None:
        path = self.path.split("?", 1)[0].rstrip("/") or "/"
        comps = self.server.components
        if path in ("/", "/barcli"):
            self._send(200, [c.describe() for c in comps.values()])
        elif path in comps:
            self._send(200, comps[path].describe())
        elif path == "/barcli/jobs":  # not a component: what the plan jobs are doing
            self._send(200, [{"id": j.id, "solver": j.solver, "state": j.state, "status": j.status_line(),
                              "error": str(j.error) if j.error else None}
                             for j in list(self.server.jobs.jobs.values())])
        else:
            self._send(404, hops_error(f"no barcli component at {path}; components: " + ", ".join(sorted(comps))))

    def _post(self) -> None:
        path = self.path.split("?", 1)[0]
        if path.rstrip("/") in ("", "/"):
            raise _Reply(405, hops_error("nothing to solve at /: POST to a component, e.g. /barcli/plan"))
        payload = self._payload = self._read_json()
        comp = self.server.component_for(path, payload)
        try:
            inputs = decode_inputs(comp, payload)
            kwargs = self._resolve(comp, inputs)
        except BarcliError as e:
            raise _Reply(400, hops_error(error_line(e))) from None
        solver = comp.uri.rsplit("/", 1)[-1]
        cfg = self.server.config
        is_plan = solver == "plan"
        try:
            job = self.server.jobs.submit(solver, kwargs, cfg.time_limit if is_plan else cfg.quick_limit,
                                          key=request_key(solver, kwargs) if is_plan else "", quick=not is_plan)
        except JobFailed as e:
            raise _Reply(503, hops_error(str(e))) from None
        self._wait_and_reply(comp, job, cfg.wait if is_plan else None)

    def _resolve(self, comp: Component, inputs: dict) -> dict:
        cfg = self.server.config
        out = dict(inputs)
        for name, value in inputs.items():
            if name in DOCUMENT_INPUTS and value is not None:
                try:
                    out[name] = resolve_document(value, name, cfg.workdir)
                except InputError as e:
                    if comp.uri != "/barcli/validate" or not value.strip()[:1] in ("{", "["):
                        raise
                    out[name] = Source("unreadable", str(e), "")  # validate reports broken JSON as a finding
        if comp.uri == "/barcli/plan_view" and out.get("Design") is None and isinstance(out.get("Plan"), Source):
            out["PlanDesigns"] = plan_design_candidates(out["Plan"], cfg.workdir, self.server.planned_designs())
        if comp.uri == "/barcli/network" and not inputs.get("Units"):
            out["Units"] = _units_of(self._payload)
        out["workdir"] = cfg.workdir
        return out

    def _wait_and_reply(self, comp: Component, job, wait: Optional[float]) -> None:
        job.attach()
        disconnected = False
        try:
            t_end = None if wait is None else time.monotonic() + wait
            while not job.wait(0.1):
                if _client_gone(self.connection):
                    disconnected = True
                    self.close_connection = True
                    return
                if t_end is not None and time.monotonic() >= t_end:
                    job.handed_off = True
                    self._reply_running(comp, job)
                    return
        finally:
            job.detach(disconnected)
        if job.error is not None:
            status = 400 if job.error.client else 500
            raise _Reply(status, hops_error(str(job.error)))
        self._send(200, encode_outputs(comp, job.outputs))

    def _reply_running(self, comp: Component, job) -> None:
        """202 (not 200, so Hops does not cache it): Status says the job id; solve again to poll."""
        values = {"Status": job.status_line(),
                  "_warnings": [f"barcli: plan {job.status_line()}; solve again with the same inputs to poll "
                                "(recompute, or a Trigger/Timer on the inputs)"]}
        self._send(202, encode_outputs(comp, values))


def make_server(config: ServeConfig, plan_backend: Any = None) -> BarcliHopsServer:
    """A bound, not yet serving, server (``serve_forever()`` runs it; port 0 picks a free port).

    ``plan_backend``: where plans run, e.g. ``DaskBackend(client)``; default local worker processes.
    """
    from .hops import ghhops

    ghhops()
    return BarcliHopsServer(config, plan_backend=plan_backend)


__all__ = ["BarcliHopsServer", "MAX_BODY_BYTES", "ServeConfig", "make_server", "plan_design_candidates",
           "resolve_document"]
