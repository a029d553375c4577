"""TCP speed caps of plan actions (m/s), from the declared phases: linear phases at their ``speed_cap``.

Its own module so that timing (re-timing) and tcp (TCP paths of Cartesian actions) share it
without importing each other. The properties come from the templates' ``Phase``
(``barcli.motion.templates``: ``path``, ``speed_cap``), never from template names.
"""

from __future__ import annotations

from typing import Optional

from ..model.plan import Action
from ..model.request import PlanRequest
from .phases import action_phase


def action_tcp_speed(action: Action, request: Optional[PlanRequest], where: str = "") -> Optional[float]:
    """TCP speed cap (m/s) of an action: ``parameters.tcp_speed``, else its phase's ``speed_cap`` field of
    ``request`` (None: the field's default) when the phase is linear, else None (free: joint limits only).

    Built-in: the extrude phase at ``extrusion_speed``, the other phases of pick, place and extrude at
    ``linear_speed``; transit and transfer are free.
    """
    if "tcp_speed" in action.parameters:
        return float(action.parameters["tcp_speed"])
    phase = action_phase(action, where)
    if phase.path != "linear" or phase.speed_cap is None:
        return None
    if request is None:
        return float(PlanRequest.model_fields[phase.speed_cap].default)
    return float(getattr(request, phase.speed_cap))
