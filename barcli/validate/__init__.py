"""Semantic checks of barcli documents: what a schema cannot say about a design, cell, request or plan.

Every check returns ``barcli.model.Finding``s whose ``path`` is the JSON path of the offending
value in the COMPAS envelope (``$.data.bars[3].axis``) and whose message says, in a sentence a
designer understands, what is wrong and what to do. ``severity="warning"`` marks things that
are odd but plannable; anything that makes a design unbuildable or unplannable is an error.
One module per document kind (``network`` runs the design checks of ``materials``, ``bars``,
``nodes``, ``joints``, ``penetration``, ``supports`` in order; ``cell``, ``request``, ``plan``),
``process`` cross-checks a design's process against a cell's tool; tolerances live in ``limits``.
"""

from __future__ import annotations

import os
from typing import Any, Optional

from ..model import Finding
from .cell import validate_cell
from .limits import _MM_HINT, BALL_TOL, NEAR_NODE_TOL, NODE_TOL, PENETRATION_TOL, POINT_TOL
from .network import validate_network, units_findings
from .penetration import candidate_pairs
from .plan import validate_plan
from .process import validate_process_tool
from .request import validate_request

__all__ = ["BALL_TOL", "NEAR_NODE_TOL", "NODE_TOL", "PENETRATION_TOL", "POINT_TOL", "_MM_HINT",
           "candidate_pairs", "units_findings", "validate_cell", "validate_document", "validate_network",
           "validate_plan", "validate_process_tool", "validate_request"]


def validate_document(kind: str, model: Any, source: Optional[str | os.PathLike] = None,
                      root: str = "$.data", **context: Any) -> list[Finding]:
    """Semantic findings for a loaded document of ``kind`` (BarNetwork, RobotCell, PlanRequest, Plan).

    ``source``: the file it came from (lets cell paths be checked); ``context``: e.g. ``network=``
    for plans. Unknown kinds give no findings.
    """
    if kind == "BarNetwork":
        return validate_network(model, root=root)
    if kind == "RobotCell":
        return validate_cell(model, root=root, source=source)
    if kind == "PlanRequest":
        return validate_request(model, root=root)
    if kind == "Plan":
        return validate_plan(model, root=root, network=context.get("network"))
    return []
