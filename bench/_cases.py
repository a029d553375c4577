"""What a bench script that plans benchmark cases does first, before any work: read ``cases.json`` and
check that every case it was asked for is there, or say in one line why not.

    from _cases import need_cases          # bench/ is the script's folder, so first on sys.path
    cases = need_cases(__file__, args.cases_dir, names)
    if cases is None:
        return 2
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Iterable, Optional

from barcli.errors import BarcliError
from barcli.importers.benchmark import BenchmarkCases, case_record, read_cases


def need_cases(script: str, cases_dir: "Path | str", names: Optional[Iterable[str]] = None) -> Optional[BenchmarkCases]:
    """The cases of ``cases_dir`` with every one of ``names`` among them; else None, after printing
    ``bench/<script>: <message>`` (one line, naming the folder or the file) on stderr: the caller returns 2."""
    try:
        cases = read_cases(cases_dir)
        for name in names or ():
            case_record(cases_dir, name, cases)
    except BarcliError as e:
        print(f"bench/{Path(script).name}: {e}", file=sys.stderr)
        return None
    return cases
