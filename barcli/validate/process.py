"""The cross-check of a design's process against a cell's tool (the tool kind the process declares it needs)."""

from __future__ import annotations

from typing import Iterable, Optional

from ..model import Finding, RobotCell


def validate_process_tool(process: Optional[str], need: Optional[str], cell: RobotCell, cell_name: str = "",
                          alternatives: Iterable[str] = (), subject: str = "design",
                          path: str = "$.data.process") -> list[Finding]:
    """An error when the cell's tool is not the kind ``need`` that ``process`` needs (its
    ``Process.tool_kind``: assembly a gripper, extrusion an extruder; None: nothing to check);
    ``alternatives`` (cells that can) go into the message."""
    have = cell.tool.kind
    if need is None or have == need:
        return []
    alts = list(alternatives)

    def a(kind: str) -> str:
        return ("an " if kind[:1] in "aeiou" else "a ") + kind

    fix = f"use {' or '.join(alts)}" if alts else f"no catalog cell has {a(need)}: give a cell with tool.kind {need!r}"
    return [Finding(path, f"{subject} is {process} but cell {cell_name or cell.name or '?'} has {a(have)}; {fix}",
                    code="process-tool")]
