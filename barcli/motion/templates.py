"""Action templates: parameterised robot skills (transit, pick, transfer, place, extrude, ...).

A template names its parameters and says how it is planned and run. *Primitives* (pick, place,
extrude) are planned per element from the element's pose and the partial structure;
*connections* (transit, transfer) join the end of one primitive to the start of the next and are
planned afterwards, as in Huang et al.'s plan skeletons. Each template lists its *phases* (the
``parameters["phase"]`` of its actions) with what export and ``barcli check`` need to know: a
straight TCP line or a free joint-space path, the request field capping the TCP speed, the tool
signal, and what the phase may touch by design: its ``contact`` kind, the one definition of the
contact rule the planner and ``barcli check`` both apply (``barcli.collision.contact``). Processes
declare their templates (``barcli.motion.processes``); this module only holds the registry.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Optional

from ..collision import ContactKind

#: what a phase may touch by design: the bars the element is joined to (at the final contact),
#: or the element itself where the tool lets go of it / leaves it (first configuration)
Touch = Literal["joined bars", "element at release"]


@dataclass(frozen=True)
class Phase:
    """One phase of a template's actions (``Action.parameters["phase"]``): what export and check read.

    ``path``: "linear" (a straight TCP line: export caps its TCP speed, records its ``tcp_path`` and
    blends its RAPID waypoints with the linear zone) or "free" (joint space, the free zone);
    ``speed_cap``: the ``PlanRequest`` field (m/s) capping the TCP speed of a linear phase, None:
    joint limits only; ``tool_on``: gripper closed / extruder on; ``may_touch``: contacts allowed by
    design, in words (what the planner and ``barcli check`` apply is ``contact``);
    ``builds``: the element stands in the structure once this phase is done (printed, or laid in
    its final pose), so ``barcli check`` counts it as an obstacle from the next action on (a
    released held element stands too, without a flag);
    ``traces``: the TCP runs along the element from node ``direction[0]`` to ``direction[1]``
    (extrusion): the action records ``direction``, fit-up starts from its first node and
    ``barcli check`` verifies both ends.
    ``contact``: the contact rule's kind for the phase ("clear", "insert", "release", "nozzle";
    ``barcli.collision.contact``), ``first_contact``: the kind at its first configuration and the
    segment after it, if different (the gripper opening around the bar it just placed).
    """

    name: str
    path: Literal["linear", "free"] = "linear"
    speed_cap: Optional[str] = "linear_speed"
    tool_on: bool = False
    may_touch: tuple[Touch, ...] = ()
    builds: bool = False
    traces: bool = False
    contact: ContactKind = "clear"
    first_contact: Optional[ContactKind] = None


@dataclass(frozen=True)
class ActionTemplate:
    """One action template.

    ``connection``: planned after the primitives it joins (RRT in joint space); ``holding``: the
    element is attached to the tool during it; ``tool_on``: gripper closed / extruder on (the
    template as a whole; phases say it per phase); ``parameters``: the names of its free
    parameters (documentation and plan output); ``phases``: see :class:`Phase` (a connection has
    one phase named like the template).
    """

    name: str
    connection: bool = False
    holding: bool = False
    tool_on: bool = False
    parameters: tuple[str, ...] = field(default_factory=tuple)
    phases: tuple[Phase, ...] = ()

    def phase(self, name: Optional[str]) -> Phase:
        """The phase called ``name`` (None or unknown: the first phase; a template without phases: one
        free phase named like it)."""
        for p in self.phases:
            if p.name == name:
                return p
        return self.phases[0] if self.phases else Phase(self.name, "free", None, self.tool_on)


TEMPLATES: dict[str, ActionTemplate] = {}


def register_template(template: ActionTemplate) -> ActionTemplate:
    """Add (or replace) a template in the registry; returns it."""
    TEMPLATES[template.name] = template
    return template


# the connections every process shares
TRANSIT = register_template(ActionTemplate(
    "transit", connection=True, parameters=("q_from", "q_to"),
    phases=(Phase("transit", "free", None, tool_on=False),)))
TRANSFER = register_template(ActionTemplate(
    "transfer", connection=True, holding=True, tool_on=True, parameters=("q_from", "q_to", "grasp"),
    phases=(Phase("transfer", "free", None, tool_on=True),)))
