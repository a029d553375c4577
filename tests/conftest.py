"""Shared fixtures: where the repo and the benchmark cases are; a fresh interpreter to run code in."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from barcli.errors import BarcliError
from barcli.importers.benchmark import CASES_DIR_ENV, read_cases

REPO_ROOT = Path(__file__).resolve().parents[1]
BENCH_CASES = REPO_ROOT / "bench" / "cases"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def shared_cases() -> Path:
    """The benchmark designs shipped in ``bench/cases`` (or a folder laid out the same at
    ``$BARCLI_SHARED_CASES``); never skipped: a missing or broken folder fails the tests using it."""
    where = Path(os.environ.get(CASES_DIR_ENV) or BENCH_CASES)
    try:
        read_cases(where)
    except BarcliError as e:
        pytest.fail(f"benchmark cases unusable : {e}", pytrace=False)
    return where


@pytest.fixture
def fresh_python():
    """Run Python source in a new interpreter (nothing imported yet: what a fresh ``barcli`` process
    loads is what the code sees); returns its stdout, failing the test with its stderr if it fails."""
    def run(code: str) -> str:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        return out.stdout
    return run
