"""barcli.api: the library entry points the CLI, watch and bench call."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from barcli import api
from barcli.errors import InputError, ValidationFailed
from barcli.model import dumps_document

CELL = "abb_irb4600_40_255_track"


@pytest.fixture(scope="module")
def arch(repo_root):
    return api.load_design(repo_root / "examples" / "tet_arch.json")


@pytest.fixture(scope="module")
def no_motion_plan(arch):
    return api.plan(arch, CELL, {"motion": False, "seed": 0})


def test_plan_builds_every_bar_once_within_tolerance(arch, no_motion_plan):
    p = no_motion_plan
    assert p.status == "solved"
    assert sorted(p.sequence) == sorted(arch.bar_ids)
    assert p.cell == CELL
    assert max(s.max_deformation for s in p.steps) <= 0.005


def test_plan_deformations_match_an_independent_analysis(arch, no_motion_plan):
    """Each step's recorded deformation is what a fresh FEA model gives for the bars built so far."""
    built = []
    for step in no_motion_plan.steps:
        built.append(step.element)
        res = api.analyze(arch, built)
        assert res.feasible
        assert step.max_deformation == pytest.approx(res.max_displacement, rel=1e-9, abs=1e-12)


def test_cli_plan_is_the_api_plan(repo_root, tmp_path, no_motion_plan):
    out = tmp_path / "p.json"
    subprocess.run([sys.executable, "-m", "barcli", "plan", str(repo_root / "examples" / "tet_arch.json"),
                    "--cell", CELL, "--no-motion", "--reproducible", "-o", str(out)], check=True,
                   capture_output=True)
    cli = json.loads(out.read_text())
    assert cli["data"]["sequence"] == list(no_motion_plan.sequence)
    mine = json.loads(dumps_document(no_motion_plan))
    assert [s["max_deformation"] for s in cli["data"]["steps"]] == [s["max_deformation"] for s in mine["data"]["steps"]]


def test_load_design_from_dict_and_errors(repo_root):
    doc = json.loads((repo_root / "examples" / "tet_arch.json").read_text())
    net = api.load_design(doc)
    assert len(net.bars) == 21
    doc["data"]["bars"][0]["radius"] = -1.0
    with pytest.raises(ValidationFailed):
        api.load_design(doc)
    with pytest.raises(InputError):
        api.load_design(42)


def test_load_request_names_the_bad_field(arch):
    req = api.load_request({"tolerance": 0.002}, arch, seed=3)
    assert (req.tolerance, req.seed, req.process) == (0.002, 3, arch.process)
    with pytest.raises(InputError, match="tolerance"):
        api.load_request({"tolerance": -1.0})


def test_analyze_rejects_unknown_bars(arch):
    with pytest.raises(InputError, match="no bar 9999"):
        api.analyze(arch, [9999])


def test_plan_records_content_hashes_of_its_inputs(repo_root, arch, no_motion_plan):
    from barcli.model import content_hash

    assert no_motion_plan.design_sha256 == content_hash(api.load_design(repo_root / "examples" / "tet_arch.json"))
    assert no_motion_plan.cell_sha256 == api.cell_hash(api.load_cell(CELL))
    moved = arch.model_copy(update={"name": arch.name + "-variant"})
    assert content_hash(moved) != no_motion_plan.design_sha256


def test_readme_python_example_runs_and_gives_a_sound_plan(repo_root, tmp_path, monkeypatch):
    """The README's five-line library example, run as written from the checkout: a solved plan of
    every bar, which ``api.check`` calls sound, and RAPID modules on disk."""
    import contextlib
    import io
    import re

    text = (repo_root / "README.md").read_text()
    block = re.search(r"```python\n(from barcli import api\n.*?)```", text, re.S)
    assert block, "README has no ```python block starting 'from barcli import api'"
    code = block.group(1)
    assert len(code.strip().splitlines()) <= 5
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(repo_root / "examples")
    scope: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), scope)
    plan, report = scope["plan"], scope["report"]
    assert plan.status == "solved"
    assert sorted(s.element for s in plan.steps) == sorted(scope["design"].bar_ids)
    assert report.ok and report.segments_checked > 0
    assert out.getvalue().startswith("solved [")
    assert list((tmp_path / "out" / "rapid").glob("*.mod"))
