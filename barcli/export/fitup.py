"""Record the fit-up gap (m) of every step of a solved plan (``barcli.fea.fitup`` defines the gap)."""

from __future__ import annotations

from typing import Optional

from ..model import BarNetwork, Plan
from ..model.names import process_traits
from .phases import action_phase


def from_node(process: Optional[str]) -> bool:
    """Does the registered ``process`` build its elements from a node (``Process.from_node``: a phase traces
    the element, extrusion)? Then fit-up and compensation start from that node (``barcli.fea.fitup``)."""
    return process_traits(process).from_node


def start_nodes(plan: Plan) -> dict[int, int]:
    """Element -> the design node it is printed from: ``direction[0]`` of its first action in a phase that
    traces the element (``Phase.traces``: extrusion)."""
    out: dict[int, int] = {}
    for si, step in enumerate(plan.steps):
        for ai, act in enumerate(step.actions):
            if act.direction is not None and action_phase(act, f"$.data.steps[{si}].actions[{ai}]").traces:
                out.setdefault(step.element, int(act.direction[0]))
                break
    return out


def fit_up_gaps(plan: Plan, network: BarNetwork, model=None) -> list[Optional[float]]:
    """Fit-up gap (m) of each step of ``plan`` in order (None where the structure before it is infeasible).

    ``model``: a :class:`barcli.fea.StructuralModel` of ``network`` to reuse (default: a new one).
    """
    from ..fea import StructuralModel, fit_up_history

    model = model if model is not None else StructuralModel.from_network(network)
    hist = fit_up_history(model, network, [s.element for s in plan.steps], from_node=from_node(plan.process),
                          start_nodes=start_nodes(plan))
    return [None if f is None else f.gap for f in hist]


def record_fit_up(plan: Plan, network: BarNetwork, model=None) -> Plan:
    """``plan`` with ``fit_up_gap`` filled for every step (solved plans only; others are returned as they are)."""
    if plan.status != "solved" or not plan.steps:
        return plan
    gaps = fit_up_gaps(plan, network, model)
    # 12 significant digits, like max_deformation: the last ones vary with BLAS summation order
    steps = [s.model_copy(update={"fit_up_gap": None if g is None else float(f"{g:.12g}")})
             for s, g in zip(plan.steps, gaps)]
    return plan.model_copy(update={"steps": steps})
