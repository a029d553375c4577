"""The benchmark designs shipped in ``bench/cases``: the copies are the originals (sha256 and git blob ids
against PROVENANCE.md, and against the converter's own record of each raw file), cases.json is read as
data with one-line errors, every case lands where its record says, and bench scripts refuse an empty folder."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from barcli.errors import BarcliError
from barcli.importers import base_point
from barcli.importers.benchmark import case_names, case_record, load_case, read_cases

ROW = re.compile(r"^\| `([^`]+)` \| `([^`]+)` \| `([0-9a-f]{64})` \|(?: `([0-9a-f]{40})` \|)?$")


def _sha256(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _git_blob(p: Path) -> str:
    b = p.read_bytes()
    return hashlib.sha1(b"blob %d\0" % len(b) + b).hexdigest()


def _provenance_rows(cases: Path) -> dict[str, tuple[str, str, str | None]]:
    rows = {}
    for line in (cases / "PROVENANCE.md").read_text().splitlines():
        m = ROW.match(line)
        if m:
            assert m.group(1) not in rows, f"{m.group(1)} listed twice"
            rows[m.group(1)] = (m.group(2), m.group(3), m.group(4))
    return rows


def test_every_shipped_design_file_matches_its_provenance_record(shared_cases: Path) -> None:
    rows = _provenance_rows(shared_cases)
    cases = read_cases(shared_cases)
    shipped = {str(p.relative_to(shared_cases)) for p in (shared_cases / "raw").rglob("*") if p.is_file()}
    shipped |= {rec.neutral for rec in cases.cases.values() if rec.neutral}
    assert {f"raw/{rec.raw}" for rec in cases.cases.values()} <= shipped
    assert shipped == set(rows), "PROVENANCE.md and the files differ"
    for rel, (_, sha, blob) in rows.items():
        p = shared_cases / rel
        assert _sha256(p) == sha, f"{rel}: sha256 differs from PROVENANCE.md"
        if blob:
            assert _git_blob(p) == blob, f"{rel}: git blob id differs from PROVENANCE.md"
    # each repository's licence text travels with its files
    for repo, holder in (("coop_assembly", "Create Chaos Princeton"), ("assembly_instances", "Yijiang Huang")):
        text = (shared_cases / "raw" / repo / "LICENSE").read_text()
        assert "Permission is hereby granted, free of charge" in text and f"Copyright (c) 2019 {holder}" in text


def test_raw_copies_are_the_files_the_neutral_cases_were_converted_from(shared_cases: Path) -> None:
    """The converter recorded the sha256 of the original it read; the raw copy and the record agree."""
    cases = read_cases(shared_cases)
    rows = _provenance_rows(shared_cases)
    assert sum(rec.neutral is not None for rec in cases.cases.values()) == 15
    for name, rec in cases.cases.items():
        if rec.neutral is None:
            continue
        neutral = json.loads((shared_cases / rec.neutral).read_text())
        raw = shared_cases / "raw" / rec.raw
        assert neutral["meta"]["source_sha256"] == _sha256(raw), name
        assert neutral["process"] == rec.process and neutral["name"] == name
        repo, src = neutral["source"].split(":", 1)
        assert rec.raw.startswith(repo + "/") and rows[f"raw/{rec.raw}"][0] == src
        assert neutral["meta"]["source_commit"] in (shared_cases / "PROVENANCE.md").read_text()
        if rec.paper:  # the converter's paper record and cases.json agree
            p = neutral["meta"]["paper"]
            assert (p["paper_name"], p["planning_time_min"]) == (rec.paper.name, rec.paper.planning_minutes)
            assert rec.tolerance_source != "paper" or p["deformation_tol_mm"] == pytest.approx(rec.tolerance_m * 1e3)


def test_every_case_lands_where_its_record_says(shared_cases: Path) -> None:
    """Placed bar ends = R (neutral ends - base point) + build_plate_center + lift, the neutral file being
    the independent converter's metres of the same original."""
    from barcli.robot import load_cell

    cases = read_cases(shared_cases)
    assert len(cases.cases) == 15
    for cell in {rec.cell for rec in cases.cases.values()}:
        load_cell(cell)  # every case's cell is in the robot catalog
    for name in case_names(shared_cases):
        if cases.cases[name].neutral is None:
            continue
        case = load_case(shared_cases, name, cases)
        pl = json.loads((shared_cases / "cases.json").read_text())["cases"][name]["placement"]
        neutral = json.loads((shared_cases / cases.cases[name].neutral).read_text())
        ends = np.array([[b["start"], b["end"]] for b in neutral["bars"]]).reshape(-1, 3)
        base = np.array([ends[:, 0].mean(), ends[:, 1].mean(), ends[:, 2].min()])
        lift = pl["bottom_buffer"] + (neutral["bars"][0]["radius"] if pl["lift_by_bar_radius"] else 0.0)
        target = np.asarray(pl["build_plate_center"]) + [0.0, 0.0, lift]
        assert pl["roll"] == pl["pitch"] == 0.0
        c, s = np.cos(pl["yaw"]), np.sin(pl["yaw"])
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        expected = (ends - base) @ rz.T + target
        assert np.allclose(case.network.endpoints().reshape(-1, 3), expected, atol=5e-6), name  # 1e-6 m rounding
        assert np.allclose(base_point(case.network), target, atol=5e-6), name
        assert case.tolerance == cases.cases[name].tolerance_m > 0


def _write_cases(tmp_path: Path, shared_cases: Path, edit) -> Path:
    """A copy of the cases folder with cases.json edited by ``edit(doc)``."""
    d = tmp_path / "cases"
    shutil.copytree(shared_cases, d)
    doc = json.loads((d / "cases.json").read_text())
    edit(doc)
    (d / "cases.json").write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return d


def _set(path: str, value):
    def edit(doc):
        *head, last = path.split(".")
        node = doc
        for k in head:
            node = node[k]
        if value is KeyError:
            del node[last]
        else:
            node[last] = value
    return edit


@pytest.mark.parametrize("path, value, says", [
    ("cases.SP_arch.tolerance_m", "5 mm", "$.cases.SP_arch.tolerance_m: Input should be a valid number"),
    ("cases.SP_arch.tolerance_m", float("nan"), "$.cases.SP_arch.tolerance_m"),
    ("cases.SP_arch.tolerance_m", -0.005, "$.cases.SP_arch.tolerance_m: Input should be greater than 0"),
    ("cases.IT_arch.placement.yaw", float("inf"), "$.cases.IT_arch.placement.yaw"),
    ("cases.IT_arch.placement.build_plate_center", [1.0, 2.0], "$.cases.IT_arch.placement.build_plate_center"),
    ("cases.IT_arch.tolerence_m", 0.003, "$.cases.IT_arch.tolerence_m: unknown field"),
    ("cases.IT_arch.process", "welding", "$.cases.IT_arch.process"),
    ("cases.IT_arch.raw", "../../../etc/passwd", "must be a relative path inside the cases folder"),
    ("cases.IT_arch.raw", "coop_assembly/nope.json", "$.cases.IT_arch.raw: file raw/coop_assembly/nope.json is missing"),
    ("cases.IT_arch.paper", KeyError, "tolerance_source is 'paper' but the case has no paper figures"),
    ("cases.SP_column.reference.search_time_s", [100, 50], "must be [fastest, slowest]"),
    ("cases", {}, "$.cases: Dictionary should have at least 1 item"),
])
def test_a_broken_cases_file_is_one_line_naming_the_place(tmp_path, shared_cases, path, value, says) -> None:
    d = _write_cases(tmp_path, shared_cases, _set(path, value))
    with pytest.raises(BarcliError) as e:
        read_cases(d)
    line = str(e.value)
    assert "\n" not in line and line.startswith(str(d / "cases.json")) and says in line, line


def test_missing_folder_and_unknown_case_are_one_line(tmp_path, shared_cases) -> None:
    with pytest.raises(BarcliError, match=r"no benchmark cases here \(no cases.json\).*bench/cases"):
        case_names(tmp_path)
    with pytest.raises(BarcliError, match=r"no case 'SP_arc'; the cases are 1_exp_tets, .*topopt_vault_tiny_S10"):
        case_record(shared_cases, "SP_arc")
    d = _write_cases(tmp_path, shared_cases, lambda doc: None)
    (d / "cases.json").write_text('{"about": "x", ')
    with pytest.raises(BarcliError, match="invalid JSON"):
        read_cases(d)


# every bench script that reads the benchmark cases, and how it is given the folder (scale.py plans synthetic
# frames and serve.py the README example and barcli.examples: neither reads cases)
CASES_SCRIPTS = {
    "plan.py": "flag", "motion.py": "flag", "fea.py": "flag", "robot.py": "flag", "contact.py": "flag",
    "deformed.py": "flag", "batch.py": "flag", "portfolio_overhead.py": "flag",
    "same_plans.py": "env", "nomotion.py": "env",
}


def test_every_bench_script_that_reads_cases_is_in_the_refusal_test(repo_root) -> None:
    reads = {p.name for p in (repo_root / "bench").glob("*.py")
             if not p.name.startswith("_") and re.search(r"\b(load_case|read_cases|need_cases)\b", p.read_text())}
    assert reads == set(CASES_SCRIPTS)


def test_bench_scripts_refuse_a_folder_without_cases(tmp_path, repo_root) -> None:
    """Each bench script that reads cases exits 2 with one line naming the folder, no traceback, before any
    work: nothing on stdout (no table, no sweep), no output written."""
    empty, out = tmp_path / "empty", tmp_path / "out"
    empty.mkdir()
    out.mkdir()
    extra = {"batch.py": ["--out", str(out / "batch")], "same_plans.py": [str(out / "same_plans")]}
    runs = {}
    for script, how in CASES_SCRIPTS.items():
        env = {k: v for k, v in os.environ.items() if k != "BARCLI_SHARED_CASES"}
        argv = [sys.executable, str(repo_root / "bench" / script), *extra.get(script, [])]
        if how == "flag":
            argv += ["--cases-dir", str(empty)]
        else:
            env["BARCLI_SHARED_CASES"] = str(empty)
        runs[script] = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                        cwd=tmp_path, env=env)
    for script, proc in runs.items():
        try:
            stdout, err = proc.communicate(timeout=300)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
        assert proc.returncode == 2, (script, stdout, err)
        assert "Traceback" not in err and err.strip().count("\n") == 0, (script, err)
        assert err.startswith(f"bench/{script}: {empty}: no benchmark cases here"), (script, err)
        assert stdout == "", (script, stdout)
    assert list(out.iterdir()) == [] and list(empty.iterdir()) == []


def test_readme_import_example_places_the_short_arch_as_cases_json_does(repo_root, shared_cases, tmp_path) -> None:
    """The README's ``barcli import bench/cases/raw/... --place-at ... --yaw ...`` gives the network
    ``load_case`` places from the data file."""
    import shlex

    from barcli.cli.main import main
    from barcli.model import load_document

    line = next(ln for ln in (repo_root / "README.md").read_text().splitlines()
                if ln.startswith("barcli import bench/cases/raw/coop_assembly/SP_arch.json"))
    argv = shlex.split(line)[1:]
    argv[1] = str(repo_root / argv[1])
    argv[argv.index("-o") + 1] = str(tmp_path / "sp_arch.json")
    assert main(argv) == 0
    net = load_document(tmp_path / "sp_arch.json")
    case = load_case(shared_cases, "SP_arch")
    assert np.allclose(net.endpoints(), case.network.endpoints(), atol=1e-9)
