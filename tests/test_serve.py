"""``barcli serve``: a real server on 127.0.0.1 (a subprocess), real HTTP requests in Hops's format.

Requests are built as Grasshopper's Hops component builds them (compute.rhino3d
``RemoteDefinition.CreateSolveInput``): every input a ``{"ParamName", "InnerTree"}`` tree whose
items are ``{"type": <.NET type>, "data": <JSON text>}``, on branch ``"0"`` (item/list access)
or ``"{0}"`` (GH_Path strings, what ghhops-server reads). Results are checked against the CLI
run on the same files (``barcli validate``, ``barcli plan --no-motion``, ``barcli check``).
"""

from __future__ import annotations

import http.client
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

TOKEN = "s3cret-token"
CELL = "abb_irb4600_40_255_track"
STR, BOOL, NUM, INT, LINE = "System.String", "System.Boolean", "System.Double", "System.Int32", "Rhino.Geometry.Line"


# --------------------------------------------------------------------------------------------
# a Hops client
# --------------------------------------------------------------------------------------------

def item(typ: str, value) -> dict:
    """One data-tree item as Hops sends it (Newtonsoft's JSON of the value, as text)."""
    if typ == LINE:
        (x0, y0, z0), (x1, y1, z1) = value
        value = {"From": {"X": x0, "Y": y0, "Z": z0}, "To": {"X": x1, "Y": y1, "Z": z1}}
    return {"type": typ, "data": json.dumps(value)}


def payload(path_key: str = "0", **inputs) -> dict:
    """A solve request: each input (type, value or list of values) on one branch."""
    values = []
    for name, (typ, v) in inputs.items():
        items = [item(typ, x) for x in v] if isinstance(v, list) and typ != LINE or (
            typ == LINE and v and isinstance(v[0][0], (list, tuple))) else [item(typ, v)]
        values.append({"ParamName": name, "InnerTree": {path_key: items}})
    return {"values": values}


class Client:
    def __init__(self, url: str, token: str | None = TOKEN) -> None:
        self.url, self.token = url, token

    def request(self, method: str, path: str, body: dict | bytes | None = None, headers: dict | None = None):
        data = body if isinstance(body, (bytes, type(None))) else json.dumps(body).encode("utf-8")
        h = {"Content-Type": "application/json"}
        if self.token:
            h["RhinoComputeKey"] = self.token
        h.update(headers or {})
        req = urllib.request.Request(self.url + path, data=data, method=method, headers=h)
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read())

    def get(self, path: str):
        return self.request("GET", path)

    def solve(self, path: str, body: dict, poll_until: float = 0.0):
        """POST a solve; with ``poll_until`` (s), re-POST while the answer is 202 (running), like a Timer."""
        t_end = time.monotonic() + poll_until
        while True:
            status, out = self.request("POST", path, body)
            if status != 202 or time.monotonic() > t_end:
                return status, out
            time.sleep(0.3)


def outputs(resp: dict) -> dict:
    """Output values by name, decoded (a single item unwrapped for item outputs)."""
    import rhino3dm

    out = {}
    for tree in resp["values"]:
        items = [x for k in sorted(tree["InnerTree"]) for x in tree["InnerTree"][k]]
        vals = []
        for x in items:
            v = json.loads(x["data"])
            if x["type"] == LINE:
                v = ((v["From"]["X"], v["From"]["Y"], v["From"]["Z"]), (v["To"]["X"], v["To"]["Y"], v["To"]["Z"]))
            elif x["type"] == "Rhino.Geometry.Curve":
                c = rhino3dm.CommonObject.Decode(v)
                v = [(c.Point(i).X, c.Point(i).Y, c.Point(i).Z) for i in range(c.PointCount)]
            vals.append(v)
        out[tree["ParamName"]] = vals
    return out


def barcli(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "barcli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


# --------------------------------------------------------------------------------------------
# the server
# --------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def workdir(tmp_path_factory, repo_root):
    from barcli.examples import tet_chain_arch
    from barcli.model import save_document

    d = tmp_path_factory.mktemp("serve_workdir")
    (d / "tet_arch.json").write_bytes((repo_root / "examples" / "tet_arch.json").read_bytes())
    save_document(tet_chain_arch(n_tets=2, name="tet_arch_9"), d / "small.json")  # plans with motion in seconds
    (d.parent / "outside.json").write_bytes((repo_root / "examples" / "tet_arch.json").read_bytes())
    return d


@pytest.fixture(scope="module")
def server(workdir, repo_root, tmp_path_factory):
    log = tmp_path_factory.mktemp("serve_log") / "stderr.txt"
    with open(log, "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "barcli", "serve", "--port", "0", "--workdir", str(workdir),
                                 "--token", TOKEN, "--workers", "2", "--wait", "1", "--quiet"],
                                stdout=subprocess.DEVNULL, stderr=err, cwd=repo_root)
    url = None
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end and url is None:
        text = log.read_text()
        if "http://" in text:
            url = text.split("http://", 1)[1].split("/", 1)[0]
        elif proc.poll() is not None:
            pytest.fail(f"barcli serve exited: {text}")
        time.sleep(0.1)
    assert url, log.read_text()
    yield Client("http://" + url), proc, log
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
    assert "Traceback" not in log.read_text(), log.read_text()


@pytest.fixture(scope="module")
def example_lines(repo_root):
    doc = json.loads((repo_root / "examples" / "tet_arch.json").read_text())["data"]
    lines = [(tuple(b["axis"]["data"]["start"]), tuple(b["axis"]["data"]["end"])) for b in doc["bars"]]
    grounded_ids = {s["bar"] for s in doc["supports"]}
    return doc, lines, [b["id"] in grounded_ids for b in doc["bars"]], doc["bars"][0]["radius"]


@pytest.fixture(scope="module")
def network_design(server, example_lines, workdir):
    client = server[0]
    doc, lines, grounded, radius = example_lines
    status, resp = client.solve("/barcli/network", payload(Bars=(LINE, lines), Radius=(NUM, [radius]),
                                                           Grounded=(BOOL, grounded), Process=(STR, "assembly")))
    assert status == 200, resp
    out = outputs(resp)
    path = workdir / "from_network.json"
    path.write_text(out["Design"][0])
    return out, path


# --------------------------------------------------------------------------------------------
# tests
# --------------------------------------------------------------------------------------------

def test_root_lists_the_five_components(server):
    status, comps = server[0].get("/")
    assert status == 200
    assert [c["Uri"] for c in comps] == ["/barcli/validate", "/barcli/network", "/barcli/analyze", "/barcli/plan",
                                         "/barcli/plan_view"]


def test_plan_component_describes_its_inputs_and_outputs(server):
    status, d = server[0].get("/barcli/plan")
    assert status == 200 and d["Uri"] == "/barcli/plan"
    assert [(p["Name"], p["ParamType"]) for p in d["Inputs"]] == [
        ("Design", "Text"), ("Cell", "Text"), ("Options", "Text"), ("NoMotion", "Boolean")]
    assert [p["Name"] for p in d["Outputs"]] == ["Plan", "Status", "Sequence", "Deformation", "TcpPaths", "Report"]
    by = {p["Name"]: p for p in d["Inputs"] + d["Outputs"]}
    assert by["Design"]["AtLeast"] == 1 and by["Options"]["AtLeast"] == 0  # optional inputs may stay unconnected
    assert by["Sequence"]["AtMost"] > 1 and by["Plan"]["AtMost"] == 1      # list vs item access
    assert by["TcpPaths"]["ParamType"] == "Curve" and all(p["Description"] for p in by.values())


def test_network_gives_a_design_barcli_validate_accepts(server, network_design, example_lines):
    out, path = network_design
    r = barcli("validate", path)
    assert r.returncode == 0, r.stdout + r.stderr
    doc, *_ = example_lines
    # the joints found are the example generator's own contacts (it solved them by Newton's method)
    made = json.loads(out["Design"][0])["data"]
    assert sorted(tuple(j["bars"]) for j in made["joints"]) == sorted(tuple(j["bars"]) for j in doc["joints"])
    assert len(out["Joints"]) == len(doc["joints"])
    for (p, q), j in zip(out["Joints"], sorted(made["joints"], key=lambda j: tuple(j["bars"]))):
        assert p == pytest.approx(j["points"][0]["data"]) and q == pytest.approx(j["points"][1]["data"])


def test_the_request_hops_really_sends_to_folder_solve_with_a_pointer(server, example_lines, network_design):
    """Hops posts to the URL's folder + "solve" with the last segment as pointer, and the document units."""
    client = server[0]
    doc, lines, grounded, radius = example_lines
    mm = [(tuple(1000 * c for c in p), tuple(1000 * c for c in q)) for p, q in lines]
    body = payload(Bars=(LINE, mm), Radius=(NUM, [1000 * radius]), Grounded=(BOOL, grounded))
    body.update({"absolutetolerance": 0.01, "angletolerance": 1.0, "modelunits": "Millimeters", "dataversion": 8,
                 "cachesolve": True, "recursionlevel": 0, "pointer": "network"})
    status, resp = client.solve("/barcli/solve", body)
    assert status == 200, resp
    made = json.loads(outputs(resp)["Design"][0])["data"]
    in_m = json.loads(network_design[0]["Design"][0])["data"]
    assert made["units"] == "mm" and [tuple(j["bars"]) for j in made["joints"]] == [
        tuple(j["bars"]) for j in in_m["joints"]]
    for a, b in zip(made["bars"], in_m["bars"]):
        assert a["axis"]["data"]["start"] == pytest.approx([1000 * c for c in b["axis"]["data"]["start"]])
    body["modelunits"] = "Feet"
    status, resp = client.solve("/barcli/solve", body)
    assert status == 400 and "set Units to m or mm" in resp["errors"][0]


def test_validate_reports_findings_with_their_json_paths(server, workdir):
    client = server[0]
    bad = json.loads((workdir / "tet_arch.json").read_text())
    bad["data"]["bars"][3]["radius"] = -1.0
    bad["data"]["joints"][0]["bars"] = [0, 99]
    status, resp = client.solve("/barcli/validate", payload(Design=(STR, json.dumps(bad)), Cell=(STR, CELL)))
    assert status == 200, resp
    out = outputs(resp)
    assert out["Valid"] == [False] and any(e.startswith("$.data.bars[3].radius") for e in out["Errors"]), out
    status, resp = client.solve("/barcli/validate", payload(Design=(STR, '{"dtype": "barcli.compas_data/BarN')))
    out = outputs(resp)
    assert status == 200 and out["Valid"] == [False] and "invalid JSON" in out["Errors"][0], resp


def test_both_branch_path_spellings_give_the_same_answer(server, example_lines, workdir):
    client = server[0]
    doc, lines, grounded, radius = example_lines
    answers = []
    for key in ("0", "{0}"):
        status, resp = client.solve("/barcli/analyze", payload(key, Design=(STR, "tet_arch.json"),
                                                               Elements=(INT, [0, 1, 2]), Scale=(NUM, 10.0)))
        assert status == 200, resp
        answers.append(outputs(resp))
    assert answers[0] == answers[1]
    from barcli import api

    truth = api.analyze(api.load_design(workdir / "tet_arch.json"), [0, 1, 2])
    assert answers[0]["MaxDeformation"][0] == pytest.approx(truth.max_displacement, rel=1e-9)
    assert answers[0]["Feasible"] == [True] and len(answers[0]["Displaced"]) == 3


def test_no_motion_plan_is_the_cli_plan(server, network_design, workdir):
    client = server[0]
    _, path = network_design
    status, resp = client.solve("/barcli/plan", payload("{0}", Design=(STR, path.read_text()), Cell=(STR, CELL),
                                                        NoMotion=(BOOL, True)), poll_until=120)
    assert status == 200, resp
    out = outputs(resp)
    assert out["Status"] == ["solved"]
    cli_plan = workdir / "cli_plan.json"
    r = barcli("plan", path, "--cell", CELL, "--no-motion", "-o", cli_plan)
    assert r.returncode == 0, r.stderr
    cli = json.loads(cli_plan.read_text())["data"]
    assert out["Sequence"] == cli["sequence"]
    assert out["Deformation"] == pytest.approx([s["max_deformation"] for s in cli["steps"]], rel=1e-9)
    # plan_view shows the same partial structure the plan names
    status, resp = client.solve("/barcli/plan_view", payload(Plan=(STR, out["Plan"][0]), Step=(INT, 4),
                                                             Design=(STR, "from_network.json")))
    assert status == 200, resp
    view = outputs(resp)
    assert view["Order"] == cli["sequence"][:5] and len(view["Built"]) == 5
    # without Design: the design this server planned (pasted JSON, so the plan names no file)
    status, resp = client.solve("/barcli/plan_view", payload(Plan=(STR, out["Plan"][0]), Step=(INT, 4)))
    assert status == 200, resp
    assert outputs(resp)["Built"] == view["Built"] and outputs(resp)["Order"] == view["Order"]


def test_plan_view_without_design_uses_the_design_the_plan_names(server, workdir):
    """Plan, Step, Time only: the bars come from the plan's design file in --workdir (checked by its
    content hash); a design that is not there, outside --workdir or changed is a Hops error."""
    from barcli import api
    from barcli.model import content_hash

    client = server[0]
    r = barcli("plan", "small.json", "--cell", CELL, "--no-motion", "-o", "view_plan.json", cwd=workdir)
    assert r.returncode == 0, r.stderr
    text = (workdir / "view_plan.json").read_text()
    plan = json.loads(text)
    assert plan["data"]["design"] == "small.json" and plan["data"]["design_sha256"]
    bars = {b["id"]: b["axis"]["data"] for b in json.loads((workdir / "small.json").read_text())["data"]["bars"]}
    want = [(tuple(bars[e]["start"]), tuple(bars[e]["end"])) for e in plan["data"]["sequence"][:4]]
    for given in (text, "view_plan.json"):  # the plan's text, or the plan as a file in --workdir
        status, resp = client.solve("/barcli/plan_view", payload(Plan=(STR, given), Step=(INT, 3), Time=(NUM, 0.0)))
        assert status == 200, resp
        view = outputs(resp)
        assert view["Order"] == plan["data"]["sequence"][:4]
        assert np.allclose(np.asarray(view["Built"], dtype=float), np.asarray(want), rtol=0.0, atol=1e-12), view
        assert not any("connect the Design" in w for w in resp["warnings"])

    def edited(**fields):
        doc = json.loads(text)
        doc["data"].update(fields)
        return json.dumps(doc)

    outside_sha = content_hash(api.load_design(workdir.parent / "outside.json", validate=False))
    cases = [(edited(design="nowhere.json"), "neither a file in the server's --workdir"),
             (edited(design="../outside.json", design_sha256=outside_sha), "neither a file in the server's --workdir"),
             (edited(design_sha256="0" * 64), "has changed since the plan was made")]
    for plan_text, why in cases:
        status, resp = client.solve("/barcli/plan_view", payload(Plan=(STR, plan_text), Step=(INT, 3)))
        assert status == 400 and resp["values"] == [] and len(resp["errors"]) == 1, resp
        msg = resp["errors"][0]
        assert msg.startswith("Design: connect Design") and why in msg and "\n" not in msg, msg
    status, resp = client.solve("/barcli/validate", payload(Design=(STR, "tet_arch.json")))
    assert status == 200 and outputs(resp)["Valid"] == [True]


def test_authorization_bearer_token(server):
    """The other way to send the token: right token served, wrong one a 401 Hops error, then served again."""
    bare = Client(server[0].url, token=None)
    right, wrong = {"Authorization": f"Bearer {TOKEN}"}, {"Authorization": "Bearer nope"}
    status, comps = bare.request("GET", "/", headers=right)
    assert status == 200 and len(comps) == 5
    status, resp = bare.request("POST", "/barcli/validate", payload(Design=(STR, "tet_arch.json")), headers=wrong)
    assert status == 401 and resp["values"] == [] and len(resp["errors"]) == 1, resp
    assert "wrong token" in resp["errors"][0] and "Authorization: Bearer" in resp["errors"][0]
    status, resp = bare.request("POST", "/barcli/validate", payload(Design=(STR, "tet_arch.json")), headers=right)
    assert status == 200 and outputs(resp)["Valid"] == [True], resp


def test_full_plan_through_the_async_path_passes_barcli_check(server, workdir):
    client = server[0]
    body = payload(Design=(STR, "small.json"), Cell=(STR, CELL), Options=(STR, "--seed 0"))
    status, resp = client.request("POST", "/barcli/plan", body)
    assert status == 202, resp  # longer than the server's --wait: a job id at once
    running = outputs(resp)["Status"][0]
    assert running.startswith(("queued", "running")) and "job " in running and resp["warnings"]
    t0 = time.monotonic()
    status, resp = client.solve("/barcli/plan", body, poll_until=180)  # the same request polls the same job
    assert status == 200, resp
    out = outputs(resp)
    assert out["Status"] == ["solved"] and out["Report"] == [""]
    plan_path = workdir / "served_plan.json"
    plan_path.write_text(out["Plan"][0])
    r = barcli("check", plan_path, "--design", workdir / "small.json", "--cell", CELL)
    assert r.returncode == 0, r.stdout + r.stderr
    plan = json.loads(out["Plan"][0])["data"]
    assert plan["motion"] and out["Sequence"] == plan["sequence"]
    paths = [a["tcp_path"] for s in plan["steps"] for a in s["actions"] if a.get("tcp_path")]
    assert paths and len(out["TcpPaths"]) == len(paths)  # api.plan fills Action.tcp_path of Cartesian actions
    for got, want in zip(out["TcpPaths"], paths):
        assert np.asarray(got, dtype=float).shape == np.asarray(want, dtype=float).shape
        assert np.allclose(np.asarray(got, dtype=float), np.asarray(want, dtype=float), rtol=0.0, atol=1e-9)
    status, jobs = client.get("/barcli/jobs")
    assert any(j["state"] == "done" and j["solver"] == "plan" for j in jobs)
    print(f"async full plan of 9 bars: {time.monotonic() - t0:.1f} s after the first poll")


def test_a_plan_that_cannot_be_found_returns_its_failure_report(server):
    client = server[0]
    status, resp = client.solve("/barcli/plan", payload(Design=(STR, "small.json"), Cell=(STR, CELL),
                                                        NoMotion=(BOOL, True), Options=(STR, "--tolerance 1e-9")),
                                poll_until=120)
    assert status == 200, resp
    out = outputs(resp)
    report = json.loads(out["Report"][0])
    assert out["Status"] == ["failed"] and "exceeds" in json.dumps(report) and report["reason"]
    assert any("no plan found" in w for w in resp["warnings"]) and resp["errors"] == []
    assert json.loads(out["Plan"][0])["data"]["report"] == report


def test_two_concurrent_plans_both_complete(server):
    client = server[0]
    results = {}

    def run(seed):
        body = payload(Design=(STR, "small.json"), Cell=(STR, CELL), NoMotion=(BOOL, True),
                       Options=(STR, f"--seed {seed} --heuristic random"))
        results[seed] = client.solve("/barcli/plan", body, poll_until=120)

    threads = [threading.Thread(target=run, args=(s,)) for s in (11, 12)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(150)
    assert sorted(results) == [11, 12]
    for status, resp in results.values():
        assert status == 200, resp
        out = outputs(resp)
        assert out["Status"] == ["solved"] and sorted(out["Sequence"]) == list(range(9))


def _raw(client: Client, head: bytes, body: bytes = b"") -> tuple[int, dict]:
    host, port = client.url[len("http://"):].split(":")
    with socket.create_connection((host, int(port)), timeout=30) as s:
        s.sendall(head + body)
        conn = http.client.HTTPResponse(s)
        conn.begin()
        return conn.status, json.loads(conn.read())


@pytest.mark.parametrize("case", ["malformed", "not_hops", "invalid_design", "outside_workdir", "wrong_token",
                                  "no_token", "oversized", "bad_options", "unknown_input"])
def test_bad_requests_get_one_line_hops_errors_and_the_server_keeps_serving(server, case, workdir):
    client = server[0]
    if case == "malformed":
        status, resp = client.request("POST", "/barcli/validate", b'{"values": [')
        want = (400, "not JSON")
    elif case == "not_hops":
        status, resp = client.request("POST", "/barcli/validate", {"inputs": []})
        want = (400, '{"values"')
    elif case == "invalid_design":
        bad = json.loads((workdir / "tet_arch.json").read_text())
        bad["data"]["bars"][3]["radius"] = -1.0
        status, resp = client.solve("/barcli/plan", payload(Design=(STR, json.dumps(bad)), Cell=(STR, CELL)))
        want = (400, "$.data.bars[3].radius")
    elif case == "outside_workdir":
        status, resp = client.solve("/barcli/analyze", payload(Design=(STR, "../outside.json")))
        want = (400, "outside the server's --workdir")
    elif case == "wrong_token":
        status, resp = Client(client.url, token="nope").get("/")
        want = (401, "wrong token")
    elif case == "no_token":
        status, resp = Client(client.url, token=None).request(
            "POST", "/barcli/validate", payload(Design=(STR, "tet_arch.json")))
        want = (401, "token")
    elif case == "oversized":
        head = (f"POST /barcli/validate HTTP/1.1\r\nHost: x\r\nRhinoComputeKey: {TOKEN}\r\n"
                f"Content-Type: application/json\r\nContent-Length: {64 * 2**20 + 1}\r\n\r\n").encode()
        status, resp = _raw(client, head, b'{"values": []}')
        want = (413, "64 MiB")
    elif case == "bad_options":
        status, resp = client.solve("/barcli/plan", payload(Design=(STR, "tet_arch.json"), Cell=(STR, CELL),
                                                            Options=(STR, "--tolerance nan")))
        want = (400, "Options: --tolerance")
    else:
        status, resp = client.solve("/barcli/validate", payload(Design=(STR, "tet_arch.json"), Colour=(STR, "red")))
        want = (400, "no input 'Colour'")
    assert status == want[0], resp
    assert resp["values"] == [] and len(resp["errors"]) == 1
    msg = resp["errors"][0]
    assert want[1] in msg and "\n" not in msg and "Traceback" not in msg, msg
    status, resp = client.solve("/barcli/validate", payload(Design=(STR, "tet_arch.json")))
    assert status == 200 and outputs(resp)["Valid"] == [True]


def test_a_client_that_disconnects_cancels_its_plan(server):
    client = server[0]
    body = json.dumps(payload(Design=(STR, "tet_arch.json"), Cell=(STR, CELL),
                              Options=(STR, "--seed 99"))).encode()
    head = (f"POST /barcli/plan HTTP/1.1\r\nHost: x\r\nRhinoComputeKey: {TOKEN}\r\n"
            f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n").encode()
    host, port = client.url[len("http://"):].split(":")
    s = socket.create_connection((host, int(port)), timeout=30)
    s.sendall(head + body)
    time.sleep(0.5)  # the plan has started; the server's --wait (1 s) has not passed
    s.close()
    t_end = time.monotonic() + 30
    state = None
    while time.monotonic() < t_end:
        jobs = [j for j in client.get("/barcli/jobs")[1] if j["solver"] == "plan"]
        state = jobs[-1]["state"] if jobs else None
        if state == "cancelled":
            break
        time.sleep(0.2)
    assert state == "cancelled", jobs


def test_other_hosts_need_a_token():
    r = barcli("serve", "--host", "0.0.0.0", "--port", "0")
    assert r.returncode == 2 and "--token" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_help_shows_the_three_steps():
    r = barcli("serve", "--help")
    assert r.returncode == 0
    for text in ("1. start the server", "2. in Grasshopper, drop a Hops component", "3. right-click it",
                 "/barcli/validate", "/barcli/network", "/barcli/analyze", "/barcli/plan", "/barcli/plan_view"):
        assert text in r.stdout


def test_plans_go_to_a_dask_cluster_with_scheduler(workdir, repo_root, tmp_path):
    """--scheduler: plan jobs run on the workers of a real `dask scheduler` (barcli batch's cluster)."""
    bindir = Path(sys.executable).parent
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    procs = []

    def start(cmd, name):
        log = open(tmp_path / f"{name}.log", "wb")
        procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                      cwd=repo_root))
        return procs[-1]

    try:
        start([str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
              "scheduler")
        t_end = time.monotonic() + 60  # a user starts the server once the scheduler listens
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.monotonic() < t_end and procs[0].poll() is None, (tmp_path / "scheduler.log").read_text()
                time.sleep(0.2)
        start([str(bindir / "dask"), "worker", address, "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
              "worker")
        log = tmp_path / "serve.log"
        with open(log, "w") as err:
            procs.append(subprocess.Popen([sys.executable, "-m", "barcli", "serve", "--port", "0", "--workdir",
                                           str(workdir), "--scheduler", address, "--wait", "60", "--quiet"],
                                          stdout=subprocess.DEVNULL, stderr=err, cwd=repo_root,
                                          start_new_session=True))
        t_end = time.monotonic() + 90
        while "http://" not in log.read_text():
            assert time.monotonic() < t_end and procs[-1].poll() is None, log.read_text()
            time.sleep(0.2)
        text = log.read_text()
        assert "Dask scheduler " + address in text, text
        client = Client("http://" + text.split("http://", 1)[1].split("/", 1)[0], token=None)
        status, resp = client.solve("/barcli/plan", payload(Design=(STR, "small.json"), Cell=(STR, CELL),
                                                            NoMotion=(BOOL, True)), poll_until=120)
        assert status == 200, resp
        out = outputs(resp)
        from barcli import api

        local = api.plan(workdir / "small.json", CELL, {"motion": False})
        assert out["Status"] == ["solved"] and out["Sequence"] == list(local.sequence)
        status, jobs = client.get("/barcli/jobs")
        assert jobs and jobs[-1]["state"] == "done"
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT if p is procs[-1] else signal.SIGTERM)
        for p in procs:
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
