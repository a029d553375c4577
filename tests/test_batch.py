"""`barcli batch` and `barcli plan --workers/--scheduler/--portfolio` on real Dask clusters.

A real `dask scheduler` and two `dask worker` processes on 127.0.0.1 are started once for the
module; the embedded LocalCluster is exercised through `--workers 2`. Designs are small
tetrahedral-chain arches from barcli.examples, so each plan takes about a second.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from barcli import api
from barcli.cli.main import main
from barcli.examples import tet_chain_arch
from barcli.model import load_document, save_document

CELL = "abb_irb4600_40_255_track"
BIN = Path(sys.executable).parent
BARCLI = [sys.executable, "-m", "barcli"]
# (name, n_tets, span m, width m): valid arches of 6 and 9 bars
ARCHES = [("arch_a", 1, 0.5, 0.12), ("arch_b", 1, 0.55, 0.12), ("arch_c", 2, 0.6, 0.12), ("arch_d", 2, 0.65, 0.12),
          ("arch_e", 1, 0.5, 0.11), ("arch_f", 1, 0.5, 0.13)]


ALLOWED_FAILURES = 1


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def designs(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("designs")
    out = {}
    for name, n, span, width in ARCHES:
        out[name] = folder / f"{name}.json"
        save_document(tet_chain_arch(n_tets=n, span=span, width=width, name=name), out[name])
    # infeasible by construction: bar 11 of this chain runs into bar 7 (barcli validate refuses it)
    out["arch_bad"] = folder / "arch_bad.json"
    save_document(tet_chain_arch(n_tets=4, span=0.9, width=0.12, name="arch_bad"), out["arch_bad"])
    return out


class DaskCluster:
    """A `dask scheduler` and `dask worker` processes (one thread each) on 127.0.0.1."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.procs: list[subprocess.Popen] = []
        # a task may lose one worker and run again; losing a second ends it (KilledWorker)
        env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": str(ALLOWED_FAILURES)}
        self.scheduler = self._start([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                                      "--no-dashboard"], "scheduler", env)
        from distributed import Client

        self.client = Client(self.address, timeout="30s", set_as_default=False)
        self.workers = [self.add_worker() for _ in range(2)]
        self.wait_for(2)

    def _start(self, cmd: list[str], name: str, env: dict | None = None) -> subprocess.Popen:
        log = open(self.folder / f"{name}-{len(self.procs)}.log", "wb")
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        self.procs.append(p)
        return p

    def add_worker(self, env: dict | None = None) -> subprocess.Popen:
        return self._start([str(BIN / "dask"), "worker", self.address, "--nthreads", "1", "--no-dashboard",
                            "--host", "127.0.0.1"], "worker", env)

    def wait_for(self, n: int, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while len(self.client.scheduler_info()["workers"]) != n:
            assert time.monotonic() < end, f"{n} workers did not join"
            time.sleep(0.1)

    def busy_address(self, prefix: str = "barcli-") -> str | None:
        """The address of a worker the scheduler has running one of our plans, or None."""
        for address, keys in self.client.processing().items():
            if any(str(k).startswith(prefix) for k in keys):
                return address
        return None

    def busy_worker(self, prefix: str = "barcli-") -> tuple[str, int] | None:
        """(address, pid) of a worker running one of our plans, or None."""
        address = self.busy_address(prefix)
        if address is None:
            return None
        try:
            return address, self.client.run(os.getpid, workers=[address])[address]
        except Exception:  # it just finished or died
            return None

    def assert_idle(self, why: str, timeout: float = 10.0) -> None:
        """Every worker's threads stop running plans within ``timeout`` s (cancelled tasks included)."""
        end = time.monotonic() + timeout
        while any(self.client.run(lambda dask_worker: dask_worker.state.executing_count).values()):
            assert time.monotonic() < end, why
            time.sleep(0.1)

    def close(self) -> None:
        self.client.close()
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = DaskCluster(tmp_path_factory.mktemp("dask"))
    yield c
    c.close()


def _plans(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.plan.json"))}


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def test_local_cluster_equals_one_by_one_plans(designs, tmp_path, capsys):
    out = tmp_path / "out"
    names = ["arch_a", "arch_b", "arch_c", "arch_d", "arch_bad"]
    with_motion = "arch_a"  # the smallest (6 bars) plans with robot motions, the others --no-motion
    manifest = tmp_path / "manifest.json"
    manifest.write_text(json.dumps({"version": 1, "variants": [
        {"design": str(designs[n]), **({} if n == with_motion else {"request": {"motion": False}})} for n in names]}))
    r = subprocess.run(BARCLI + ["batch", "--manifest", str(manifest), "--cell", CELL, "-o", str(out),
                                 "--workers", "2", "--reproducible", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "Warning" not in r.stderr, r.stderr
    batch = _plans(out)
    assert sorted(batch) == [f"{n}.plan.json" for n in names[:4]]  # the invalid design has no plan
    (tmp_path / "one").mkdir()
    for n in names[:4]:
        one = tmp_path / "one" / f"{n}.plan.json"  # as deep as out/: the same relative design reference
        flags = [] if n == with_motion else ["--no-motion"]
        assert main(["plan", str(designs[n]), "--cell", CELL, "-o", str(one), *flags, "--reproducible"]) == 0
        assert batch[f"{n}.plan.json"] == one.read_bytes(), n  # byte for byte
        plan = load_document(one, "Plan")
        assert plan.motion == (n == with_motion)
        if n == with_motion:
            assert plan.status == "solved" and plan.total_cycle_time > 0 and plan.steps[0].actions, n
    capsys.readouterr()
    s = _summary(out)
    assert s["complete"] and s["counts"] == {"solved": 4, "failed": 1}
    rows = {row["name"]: row for row in s["designs"]}
    assert [row["name"] for row in s["designs"]] == names  # input order
    for n in names[:4]:
        plan = load_document(out / f"{n}.plan.json", "Plan")
        assert rows[n]["status"] == "solved" and rows[n]["elements"] == len(plan.sequence)
        assert rows[n]["worst_deformation"] == max(st.max_deformation for st in plan.steps)
        assert rows[n]["worker"].startswith("tcp://127.0.0.1:")
    bad = rows["arch_bad"]
    assert bad["status"] == "failed" and bad["plan"] is None
    assert bad["failure_reason"].startswith("invalid design: $.data.bars[11].axis: the end of bar 11 sticks")
    csv_lines = (out / "summary.csv").read_text().splitlines()
    assert csv_lines[0].startswith("name,design,plan,status,failure_reason,elements,worst_deformation")
    assert len(csv_lines) == 6
    page = (out / "summary.html").read_text()
    assert page.count("<tr>") == 6 and "arch_bad" in page and "<script>" in page
    assert not list(out.glob(".*.tmp"))


def test_worker_killed_mid_task_is_retried_and_plans_check(cluster, designs, tmp_path):
    out = tmp_path / "out"
    names = ["arch_a", "arch_b", "arch_e", "arch_f"]
    proc = subprocess.Popen(BARCLI + ["batch", *[str(designs[n]) for n in names], "--cell", CELL, "-o", str(out),
                                      "--scheduler", cluster.address, "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = None
    end = time.monotonic() + 120
    while killed is None and proc.poll() is None and time.monotonic() < end:
        killed = cluster.busy_worker()
        time.sleep(0.02)
    assert killed is not None, "no task seen running"
    os.kill(killed[1], signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr
    rows = _summary(out)["designs"]
    assert [r["status"] for r in rows] == ["solved"] * 4, rows
    assert not list(out.glob(".*.tmp"))
    for n in names:
        plan = load_document(out / f"{n}.plan.json", "Plan")
        assert plan.status == "solved" and plan.motion and plan.total_cycle_time > 0
        assert plan.design == f"../../{designs[n].parent.name}/{n}.json" and plan.cell == CELL
        report = api.check(out / f"{n}.plan.json")  # independent re-check of motions, collisions, FEA
        assert report.ok, (n, report)
    cluster.wait_for(2)  # the nanny restarted the killed worker


def test_a_design_whose_workers_keep_dying_is_reported_lost(cluster, designs, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(BARCLI + ["batch", str(designs["arch_c"]), "--cell", CELL, "-o", str(out), "--scheduler",
                                      cluster.address],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kills = 0
    end = time.monotonic() + 120
    while kills <= ALLOWED_FAILURES and proc.poll() is None and time.monotonic() < end:
        busy = cluster.busy_worker("barcli-arch_c-")
        if busy is not None:
            os.kill(busy[1], signal.SIGKILL)
            kills += 1
            while cluster.busy_address("barcli-arch_c-") == busy[0]:  # until the scheduler notices
                time.sleep(0.02)
        time.sleep(0.02)
    stdout, stderr = proc.communicate(timeout=300)
    assert kills == ALLOWED_FAILURES + 1
    assert proc.returncode == 1, stderr
    rows = {r["name"]: r for r in _summary(out)["designs"]}
    assert rows["arch_c"]["status"] == "failed" and rows["arch_c"]["failure_reason"] == "worker lost"
    assert rows["arch_c"]["plan"] is None and [p.name for p in out.glob("*.json")] == ["summary.json"]
    assert not (out / "arch_c.plan.json").exists() and not list(out.glob(".*.tmp"))
    assert "arch_c: failed: worker lost" in stdout or "arch_c: failed: worker lost" in stderr
    cluster.wait_for(2)


def test_resume_after_sigint_plans_only_what_was_missing(cluster, designs, tmp_path):
    out = tmp_path / "out"
    folder = tmp_path / "sweep"
    folder.mkdir()
    variants = []
    # the 12-bar variant (with motions, the longest) starts first and is still running at Ctrl-C
    sweep = [(3, 0.8, 0.12, True), (1, 0.5, 0.12, True), (1, 0.5, 0.11, False), (1, 0.5, 0.13, False),
             (1, 0.55, 0.13, False), (2, 0.6, 0.11, False)]
    for k, (n, span, width, motion) in enumerate(sweep):
        name = f"v{k}"
        save_document(tet_chain_arch(n_tets=n, span=span, width=width, name=name), folder / f"{name}.json")
        variants.append({"name": name, "design": f"{name}.json", "parameters": {"width": width, "n_tets": n},
                         **({} if motion else {"request": {"motion": False}})})
    manifest = folder / "manifest.json"
    manifest.write_text(json.dumps({"version": 1, "variants": variants}))
    cmd = BARCLI + ["batch", "--manifest", str(manifest), "--cell", CELL, "-o", str(out), "--scheduler",
                    cluster.address, "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + 120
    while not list(out.glob("*.plan.json")) and time.monotonic() < end and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    first = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*.plan.json")}
    assert 1 <= len(first) < 6, first
    s = _summary(out)
    assert not s["complete"] and s["counts"].get("cancelled", 0) == 6 - len(first)
    cluster.assert_idle("tasks still running after Ctrl-C")

    r = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"({len(first)} from an earlier run)" in r.stdout
    now = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*.plan.json")}
    assert len(now) == 6
    assert {k: now[k] for k in first} == first  # untouched: not re-planned
    rows = _summary(out)["designs"]
    assert {r["name"] for r in rows if r["resumed"]} == {k[: -len(".plan.json")] for k in first}
    assert all(r["status"] == "solved" for r in rows)
    assert rows[0]["parameters"] == {"width": 0.12, "n_tets": 3}


def test_portfolio_winner_solved_and_reproducible(cluster, designs, tmp_path, capsys):
    outs = []
    for k in range(2):
        outs.append(tmp_path / f"p{k}.json")
        assert main(["plan", str(designs["arch_a"]), "--cell", CELL, "-o", str(outs[-1]), "--scheduler",
                     cluster.address, "--portfolio", "heuristics", "--reproducible"]) == 0
    assert outs[0].read_bytes() == outs[1].read_bytes()
    plan = load_document(outs[0], "Plan")
    assert plan.status == "solved"
    assert plan.meta["portfolio"]["member"] == "stiffplan" and plan.meta["portfolio"]["members"] == ["stiffplan", "z"]
    # the winner is exactly that member's single-configuration plan
    single = tmp_path / "single.json"
    assert main(["plan", str(designs["arch_a"]), "--cell", CELL, "-o", str(single), "--heuristic", "stiffplan",
                 "--reproducible"]) == 0
    one = load_document(single, "Plan")
    assert plan.model_copy(update={"meta": {k: v for k, v in plan.meta.items() if k != "portfolio"}}) == one
    assert api.check(plan, designs["arch_a"], CELL).ok

    # first solved wins: a race of seeded restarts, the others cancelled
    fast = tmp_path / "fast.json"
    capsys.readouterr()
    assert main(["plan", str(designs["arch_c"]), "--cell", CELL, "-o", str(fast), "--scheduler", cluster.address,
                 "--portfolio", "restarts", "--no-motion"]) == 0
    won = load_document(fast, "Plan")
    member = won.meta["portfolio"]["member"]
    assert won.status == "solved" and member.startswith("random-")
    assert (won.heuristic, won.seed) == ("random", int(member.split("-")[1]))
    assert f"won by {member}" in capsys.readouterr().out
    cluster.assert_idle("portfolio members still running")


def test_portfolio_on_the_embedded_local_cluster(designs, tmp_path):
    """`barcli plan --workers 2 --portfolio` without --scheduler: the members race on a LocalCluster; with
    --reproducible the first solved in portfolio order wins and is that member's own plan."""
    out = tmp_path / "portfolio.json"
    r = subprocess.run(BARCLI + ["plan", str(designs["arch_c"]), "--cell", CELL, "-o", str(out), "--workers", "2",
                                 "--portfolio", "heuristics", "--no-motion", "--reproducible"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    plan = load_document(out, "Plan")
    assert plan.status == "solved" and not plan.motion
    assert plan.meta["portfolio"]["member"] == "stiffplan" and plan.meta["portfolio"]["members"] == ["stiffplan", "z"]
    single = tmp_path / "single.json"
    assert main(["plan", str(designs["arch_c"]), "--cell", CELL, "-o", str(single), "--heuristic", "stiffplan",
                 "--no-motion", "--reproducible"]) == 0
    one = load_document(single, "Plan")
    assert plan.heuristic == one.heuristic == "stiffplan"
    assert plan.model_copy(update={"meta": {k: v for k, v in plan.meta.items() if k != "portfolio"}}) == one


def _plan_stopped_once_the_sequence_is_found(design, cell, reached: str, stop: str) -> dict:
    """On a Dask worker: ``api.plan`` with a batch's StopFlag on the Dask Event ``stop``; when the search
    has found its sequence and the transit/transfer phase begins, set Event ``reached`` and wait until
    the client sets ``stop`` (then let the flag's poll interval pass: the stop is due when the phase runs)."""
    from distributed import Event

    from barcli.batch import tasks

    def progress(p) -> None:
        if p.phase == "motion":
            Event(reached).set()
            assert Event(stop).wait(120), "the client never set the stop event"
            time.sleep(tasks.STOP_POLL_S)

    plan = api.plan(design, cell, progress=progress, should_stop=tasks.StopFlag(stop))
    return {"status": plan.status, "reason": plan.report.reason if plan.report else "", "sequence": plan.sequence,
            "states": plan.statistics.states_expanded, "steps": len(plan.steps)}


def _profiler_enabled() -> bool:
    import dask

    return bool(dask.config.get("distributed.worker.profile.enabled"))


def test_a_stop_reaches_a_member_planning_its_connections(designs):
    """A portfolio member that is joining transits/transfers when the race is decided stops at its next
    query (the connections phase asks the Dask stop event too), not only members still searching."""
    import cloudpickle
    import uuid

    from distributed import Event

    from barcli.batch.cluster import connect

    design = load_document(designs["arch_a"], "BarNetwork")
    free = api.plan(design, CELL)  # unstopped: it solves, and this is its sequence
    assert free.status == "solved"
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the task above is defined in this file
    try:
        with connect(1) as client:
            reached, stop = (f"barcli-test-{k}-{uuid.uuid4().hex}" for k in ("reached", "stop"))
            future = client.submit(_plan_stopped_once_the_sequence_is_found, design, CELL, reached, stop, pure=False)
            assert Event(reached, client=client).wait(120), future.exception() if future.done() else "no motion phase"
            Event(stop, client=client).set()  # what a race does when another member wins
            result = future.result(timeout=120)
            # the embedded cluster's workers do not sample the planning thread's stack (no dashboard reads it)
            assert set(client.run(_profiler_enabled).values()) == {False}
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    # the search had finished (same sequence, as many states as the free run), the connections did not
    assert result["status"] == "interrupted" and result["reason"] == "interrupted by the user"
    assert result["sequence"] == free.sequence and result["states"] == free.statistics.states_expanded
    assert result["steps"] == 0


def test_worker_with_another_barcli_stops_the_batch_at_once(cluster, designs, tmp_path):
    fake = tmp_path / "site"
    shutil.copytree(Path(api.__file__).parent, fake / "barcli", ignore=shutil.ignore_patterns("__pycache__"))
    init = fake / "barcli" / "__init__.py"
    init.write_text(init.read_text().replace('__version__ = "', '__version__ = "0.0.0+other-'))
    env = {**os.environ, "PYTHONPATH": str(fake)}
    w = cluster.add_worker(env)
    try:
        cluster.wait_for(3)
        t0 = time.monotonic()
        r = subprocess.run(BARCLI + ["batch", str(designs["arch_a"]), "--cell", CELL, "-o", str(tmp_path / "out"),
                                     "--scheduler", cluster.address], capture_output=True, text=True, timeout=120)
        assert r.returncode == 1
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "runs barcli 0.0.0+other-" in lines[0] and "same barcli" in lines[0], r.stderr
        assert not list((tmp_path / "out").glob("*.plan.json"))
        assert time.monotonic() - t0 < 30
    finally:
        os.killpg(w.pid, signal.SIGTERM)
        w.wait(20)
        cluster.wait_for(2)


@pytest.mark.parametrize("manifest, where", [
    ({"version": 1, "variants": [{"design": "a.json", "name": "../evil"}]}, "$.variants[0].name"),
    ({"version": 1, "variants": [{"design": "a.json", "colour": "red"}]}, "$.variants[0].colour"),
    ({"version": 1, "variants": [{"design": "a.json", "request": {"tolerance": -1}}]},
     "$.variants[0].request.tolerance"),
    ({"version": 1, "variants": []}, "$.variants"),
    ({"version": 2, "variants": [{"design": "a.json"}]}, "$.version"),
])
def test_bad_manifest_names_the_place(tmp_path, capsys, manifest, where):
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps(manifest))
    assert main(["batch", "--manifest", str(path), "--cell", CELL, "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"barcli: error: {path}: {where}: ") and "\n" not in err, err
    assert not (tmp_path / "out").exists()


def test_bad_inputs_fail_before_any_work(designs, tmp_path, capsys):
    m = tmp_path / "m.json"
    m.write_text('{"version": 1, "variants": [{"design": "missing.json", "parameters": {"span": NaN}}]}')
    assert main(["batch", "--manifest", str(m), "--cell", CELL, "-o", str(tmp_path / "o")]) == 1
    assert "$.variants[0].parameters" in capsys.readouterr().err
    m.write_text('{"version": 1, "variants": [{"design": "missing.json"}]}')
    assert main(["batch", "--manifest", str(m), "--cell", CELL, "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{m}: $.variants[0].design: " in err and "no such file" in err
    a = str(designs["arch_a"])
    assert main(["batch", a, a, "--cell", CELL, "-o", str(tmp_path / "o")]) == 2
    assert "two designs would write arch_a.plan.json" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main(["batch", a, "--cell", CELL, "-o", str(tmp_path / "file")]) == 2  # checked before any work
    assert "is an existing file; give a folder path" in capsys.readouterr().err
    assert main(["batch", a, "--cell", CELL, "-o", str(tmp_path / "o"), "--portfolio", "nope"]) == 2
    assert "no portfolio 'nope'" in capsys.readouterr().err
    assert main(["batch", a, "--cell", CELL, "-o", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1"]) == 1
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:1" in capsys.readouterr().err
    assert main(["plan", a, "--cell", CELL, "-o", str(tmp_path / "p.json"), "--workers", "2", "--seed", "3"]) == 2
    assert "each portfolio member sets its own seed" in capsys.readouterr().err
    assert not (tmp_path / "o").exists() and not (tmp_path / "p.json").exists()


def test_plan_help_lists_the_portfolios(capsys):
    from barcli.batch import PORTFOLIOS

    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name, members in PORTFOLIOS.items():
        assert f"{name} ({', '.join(m.describe() for m in members)})" in text
