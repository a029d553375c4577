"""Errors before work, not after (issue 11): output paths checked first, --debug anywhere, flags named
as typed with plain-words messages, the millimetre hint in analyze, and defaults shown in --help."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from barcli import api
from barcli.cli.argtypes import check_output_path
from barcli.cli.main import _subparsers, build_parser, main
from barcli.errors import InputError, RequestFieldError
from barcli.model import PlanRequest, save_document

REPO = Path(__file__).resolve().parents[1]
DESIGN = REPO / "examples" / "tet_arch.json"
CELL = "abb_irb4600_40_255_track"


def run(capsys, *argv) -> tuple[int, str, str]:
    """barcli in-process: (exit code, stdout, stderr); a usage error is argparse's SystemExit(2)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as e:
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    """A real (no-motion) plan of the example, for the commands that read one."""
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    save_document(api.plan(DESIGN, CELL, {"motion": False}), path)
    return path


# ------------------------------------------------------------------------- 1. output paths first

def test_plan_to_an_existing_directory_fails_at_once_and_writes_nothing(tmp_path):
    out_dir = tmp_path / "plans"
    out_dir.mkdir()
    t0 = time.perf_counter()
    # guard: without the check the planner runs (about a minute here) before failing
    r = subprocess.run([sys.executable, "-m", "barcli", "plan", str(DESIGN), "--cell", CELL, "-o", str(out_dir)],
                       capture_output=True, text=True, timeout=30, cwd=tmp_path)
    seconds = time.perf_counter() - t0
    line = one_line(r.stderr)
    assert r.returncode == 2, r.stderr
    assert line.startswith(f"barcli: error: -o: {out_dir} is an existing folder"), line
    assert list(out_dir.iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["plans"]
    print(f"plan -o DIR: exit 2 after {seconds:.2f} s")


# (argv with {out}, output flag, the output must be a folder)
WRITERS = [
    (["plan", str(DESIGN), "--cell", CELL, "--output", "{out}"], "--output", False),
    (["watch", str(DESIGN), "--cell", CELL, "-o", "{out}", "--max-runs", "1"], "-o", False),
    (["render", "{plan}", "-o", "{out}"], "-o", False),
    (["export", "trajectories", "{plan}", "-o", "{out}"], "-o", True),
    (["export", "rapid", "{plan}", "--cell", CELL, "-o", "{out}"], "-o", True),
    (["export", "timing", "{plan}", "--cell", CELL, "-o", "{out}"], "-o", False),
    (["export", "3dm", "{plan}", "-o", "{out}"], "-o", False),
    (["analyze", str(DESIGN), "--sequence", "{plan}", "--plot", "{out}"], "--plot", False),
    (["import", str(DESIGN), "-o", "{out}"], "-o", False),
    (["schema", "--out", "{out}"], "--out", True),
]


@pytest.mark.parametrize("argv, flag, folder", WRITERS, ids=[" ".join(w[0][:2]) for w in WRITERS])
def test_every_writer_checks_its_output_before_work(capsys, tmp_path, plan_file, argv, flag, folder):
    if folder:  # a folder output given an existing file: the file stays as it was
        out = tmp_path / "taken.txt"
        out.write_text("keep me\n")
        expect = f"{flag}: {out} is an existing file"
    else:  # a file output given an existing folder: nothing appears in it
        out = tmp_path / "taken"
        out.mkdir()
        expect = f"{flag}: {out} is an existing folder"
    args = [a.format(out=out, plan=plan_file) for a in argv]
    code, stdout, err = run(capsys, *args)
    assert code == 2 and one_line(err).startswith(f"barcli: error: {expect}"), err
    assert stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]
    assert (out.read_text() == "keep me\n") if folder else list(out.iterdir()) == []


def test_output_under_a_file_and_empty_and_overlong_paths_are_one_line_errors(capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for out, words in ((blocker / "sub" / "plan.json", f"{blocker} is a file, not a folder"),
                       ("", "expected a file path, got an empty one"),
                       (tmp_path / ("n" * 300 + ".json"), "cannot write")):
        code, _, err = run(capsys, "plan", DESIGN, "--cell", CELL, "-o", out, "--no-motion")
        assert code == 2 and one_line(err).startswith("barcli: error: -o: ") and words in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes here")
def test_a_special_file_is_refused_not_replaced(capsys, tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    code, _, err = run(capsys, "import", DESIGN, "-o", fifo)
    assert code == 2 and f"-o: {fifo} is not a regular file" in one_line(err)
    assert fifo.is_fifo() and [p.name for p in tmp_path.iterdir()] == ["pipe"]


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True,
                    reason="root may write anywhere; permission bits cannot refuse it")
def test_an_unwritable_folder_is_refused(capsys, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code, _, err = run(capsys, "plan", DESIGN, "--cell", CELL, "-o", locked / "new" / "plan.json")
        assert code == 2 and f"no permission to write in {locked}" in one_line(err)
    finally:
        locked.chmod(0o700)


def test_an_output_that_is_an_input_is_refused_and_the_input_survives(capsys, tmp_path):
    design = tmp_path / "arch.json"
    design.write_bytes(DESIGN.read_bytes())
    before = design.read_bytes()
    code, _, err = run(capsys, "plan", design, "--cell", CELL, "-o", design, "--no-motion")
    assert code == 2
    line = one_line(err)
    assert "-o" in line and "arch.json" in line and "destroy" in line
    assert design.read_bytes() == before
    # the same file reached through another path (a symlink) is the same file
    link = tmp_path / "link.json"
    link.symlink_to(design)
    code, _, err = run(capsys, "plan", design, "--cell", CELL, "-o", link, "--no-motion")
    assert code == 2 and "destroy" in one_line(err)
    assert design.read_bytes() == before


def test_export_timing_may_rewrite_its_plan_in_place(capsys, tmp_path, plan_file):
    plan = tmp_path / "plan.json"
    plan.write_bytes(plan_file.read_bytes())
    code, _, err = run(capsys, "export", "timing", plan, "-o", plan)
    assert code == 0, err
    json.loads(plan.read_text())


def test_writable_paths_pass_the_check(tmp_path):
    (tmp_path / "old.json").write_text("{}")
    check_output_path(str(tmp_path / "old.json"), "-o")          # overwriting a file is allowed
    check_output_path(str(tmp_path / "new" / "deeper" / "p.json"), "-o")  # missing parents are created
    check_output_path(str(tmp_path / "new" / "rapid"), "-o", directory=True)
    check_output_path(str(tmp_path), "-o", directory=True)       # an existing folder for a folder output
    with pytest.raises(InputError, match="existing folder"):
        check_output_path(str(tmp_path), "-o")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.json"]


def test_schema_checks_its_default_folder_too(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "schemas").write_text("not a folder\n")
    code, _, err = run(capsys, "schema")
    line = one_line(err)
    assert code == 2 and line.startswith("barcli: error: --out (default schemas/): schemas is an existing file")
    assert (tmp_path / "schemas").read_text() == "not a folder\n"


def test_schema_check_reads_and_does_not_need_a_writable_out(capsys, tmp_path):
    (tmp_path / "f").write_text("x")
    code, _, err = run(capsys, "schema", "--check", "--out", tmp_path / "f")
    assert code == 1 and "out of date" in err      # read (and found stale), not refused as an output


# ------------------------------------------------------------------------------ 2. --debug anywhere

@pytest.mark.parametrize("argv", [
    ["--debug", "plan", "d.json", "--cell", CELL, "-o", "p.json"],
    ["plan", "--debug", "d.json", "--cell", CELL, "-o", "p.json"],
    ["plan", "d.json", "--cell", CELL, "-o", "p.json", "--debug"],
    ["export", "rapid", "p.json", "--debug", "--cell", CELL, "-o", "out"],
    ["robots", "show", CELL, "--debug"],
])
def test_debug_is_accepted_before_or_after_the_subcommand(argv):
    assert build_parser().parse_args(argv).debug is True


def test_debug_not_given_is_false_at_every_level():
    assert build_parser().parse_args(["export", "rapid", "p.json", "--cell", CELL, "-o", "out"]).debug is False


# --------------------------------------------------------------- 3. flags as typed, plain words

@pytest.mark.parametrize("flag, value, words", [
    ("--max-backtracks", "-3", "--max-backtracks: expected a whole number >= 0, got -3"),
    ("--seed", "-1", "--seed: expected a whole number >= 0 and <= 4294967295, got -1"),
    ("--seed", "1.5", "--seed: expected a whole number"),
    ("--time-limit", "0", "--time-limit: expected a time in seconds > 0, got 0"),
    ("--tolerance", "nan", "--tolerance: expected a length in metres > 0, got nan"),
])
def test_plan_flag_errors_name_the_flag_and_say_what_was_expected(capsys, tmp_path, flag, value, words):
    t0 = time.perf_counter()
    code, _, err = run(capsys, "plan", DESIGN, "--cell", CELL, "-o", tmp_path / "p.json", f"{flag}={value}")
    line = one_line(err)
    assert code == 2 and line.startswith(f"barcli: error: {words}"), line
    assert "Input should" not in line and "_" not in line.split(":")[2]
    assert time.perf_counter() - t0 < 30 and not (tmp_path / "p.json").exists()


def test_a_request_field_name_typed_as_a_flag_suggests_the_flag(capsys, tmp_path):
    code, _, err = run(capsys, "plan", DESIGN, "--cell", CELL, "-o", tmp_path / "p.json", "--max_backtracks", "3")
    assert code == 2 and "(did you mean --max-backtracks?)" in one_line(err)


def test_library_request_errors_are_plain_words_with_the_field():
    with pytest.raises(RequestFieldError) as e:
        api.load_request({"max_backtracks": -3})
    assert e.value.field == "max_backtracks" and e.value.detail == "expected a whole number >= 0, got -3"
    with pytest.raises(RequestFieldError, match=r"heuristic: expected 'stiffplan', 'z', 'random' or 'dijkstra', got 'fast'"):
        api.load_request(None, heuristic="fast")


def test_cli_maps_request_fields_back_to_the_flags(tmp_path):
    from barcli.cli.plan import build_request

    args = argparse.Namespace(request=None, process=None, heuristic=None, tolerance=None, seed=None,
                              time_limit=None, max_backtracks=-3, no_motion=False)
    with pytest.raises(InputError) as e:   # a value that got past argparse: still named as the flag
        build_request(args)
    assert str(e.value) == "--max-backtracks: expected a whole number >= 0, got -3"


def test_analyze_of_a_json_array_names_the_file(capsys, tmp_path):
    arr = tmp_path / "list.json"
    arr.write_text("[1, 2, 3]")
    code, _, err = run(capsys, "analyze", arr)
    assert code == 1 and one_line(err) == (f"barcli: error: {arr}: $: expected a JSON object (a BarNetwork "
                                           "document), got an array")


# ------------------------------------------------------------------ 4. the millimetre hint in analyze

def _scale(doc: dict, k: float) -> dict:
    d = doc["data"]
    for b in d["bars"]:
        for end in ("start", "end"):
            b["axis"]["data"][end] = [x * k for x in b["axis"]["data"][end]]
        b["radius"] *= k
    for j in d["joints"]:
        for p in j["points"]:
            p["data"] = [x * k for x in p["data"]]
    for s in d["supports"]:
        s["point"]["data"] = [x * k for x in s["point"]["data"]]
        s["connector_length"] *= k
    d["connector_default"]["radius"] *= k
    return doc


def test_analyze_of_a_millimetre_design_without_units_gives_the_validators_hint(capsys, tmp_path):
    from barcli.validate import _MM_HINT

    doc = _scale(json.loads(DESIGN.read_text()), 1000.0)
    del doc["data"]["units"]
    mm = tmp_path / "mm.json"
    mm.write_text(json.dumps(doc))
    code, out, err = run(capsys, "analyze", mm)
    assert code == 1 and "EXCEEDED" in out                 # 10 m of sag: the numbers are meaningless
    assert f"barcli: warning: {mm}: $.data.bars[0]" in err and _MM_HINT in err
    code, _, verr = run(capsys, "validate", mm)            # the same words as validate's
    assert code == 1 and _MM_HINT in verr
    doc["data"]["units"] = "mm"                            # and the fix it names works
    mm.write_text(json.dumps(doc))
    code, out, err = run(capsys, "analyze", mm)
    assert code == 0 and "ok" in out and err == ""


# --------------------------------------------------------------------------- 5. defaults in --help

def _all_parsers():
    top = build_parser()
    return [top, *_subparsers(top)]


def test_every_option_with_a_default_shows_it_in_help():
    missing = []
    for parser in _all_parsers():
        text = " ".join(parser.format_help().split())
        for a in parser._actions:
            d = a.default
            if not a.option_strings or d is None or d is argparse.SUPPRESS or isinstance(d, bool):
                continue
            shown = f"{d:g}" if isinstance(d, float) else str(d)
            helptext = " ".join((a.help or "") .split()) % {"default": d}
            if "default" not in helptext or shown not in helptext or helptext not in text:
                missing.append(f"{parser.prog} {a.option_strings[-1]} (default {shown}): {a.help!r}")
    assert not missing, "\n".join(missing)


def test_plan_help_shows_the_request_defaults_read_from_the_model():
    plan = next(p for p in _all_parsers() if p.prog.endswith(" plan"))
    text = " ".join(plan.format_help().split())
    f = PlanRequest.model_fields
    assert f"--time-limit S whole search (default {f['time_limit'].default:g} s)" in text
    assert f"(default {f['seed'].default})" in text and f"(default {f['heuristic'].default})" in text
    assert (f['time_limit'].default, f['seed'].default, f['heuristic'].default) == (600.0, 0, "stiffplan")


def test_every_subcommand_has_a_description_and_export_lists_each_on_one_line():
    for parser in _all_parsers()[1:]:
        assert parser.description, parser.prog
    r = subprocess.run([sys.executable, "-m", "barcli", "export", "--help"], capture_output=True, text=True,
                       env={**os.environ, "COLUMNS": "80"}, timeout=60)
    lines = r.stdout.splitlines()
    for kind in ("trajectories", "rapid", "timing", "3dm"):
        row = next(line for line in lines if line.strip().split(" ")[0] == kind)
        assert len(row.split()) > 3, f"{kind}: description not on its line: {row!r}"
