"""Constructability: the one interface through which the search asks about robot motion.

The search (``barcli.search``) sees only this Protocol; ``MotionPlanner`` implements it.
"""

from __future__ import annotations

from typing import Callable, Optional, Protocol

from .connections import Connections
from .element_plan import ElementPlan


class Constructability(Protocol):
    """Can an element be constructed with a partial structure standing, and how are the motions joined?"""

    #: collision-check spacing of the plans (m of TCP travel, rad per joint); a checker should use these or finer
    resolution: float
    angle_step: float

    def plan_element(self, element: int, built: frozenset, full_motion: bool = True) -> Optional[ElementPlan]:
        """The element's primitives with ``built`` standing, or None (then ``failure_reason``)."""
        ...

    def connect_home(self, plan: ElementPlan, built: frozenset) -> bool:
        """Can the plan be reached from home and home from it (with ``built``)? A False rejects the
        plan: asking ``plan_element`` again gives another one."""
        ...

    def plan_connections(self, sequence: list[int], plans: dict[int, ElementPlan],
                         should_stop: Optional[Callable[[], bool]] = None) -> Connections:
        """Transit/transfer joining the plans in construction order, from and back to home; ``should_stop()``
        is asked between queries and makes the result ``interrupted``."""
        ...

    def contact_conflicts(self) -> dict[int, str]:
        """Elements no construction order can place under the contact rule (the design itself puts them
        closer than ``clearance`` to a bar they are not joined to), each with why ({} when none)."""
        ...

    def failure_reason(self, element: int) -> str:
        """Why the last ``plan_element`` of ``element`` failed ("" if it did not)."""
        ...

    def counters(self) -> dict[str, int]:
        """``ik_calls`` and ``motion_queries`` so far (for the plan's statistics)."""
        ...
