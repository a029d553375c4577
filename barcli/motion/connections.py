"""Transit and transfer: joining element plans per the plan skeleton, and to home.

Connections are planned after the primitives they join, as in Huang et al.: from the end of one
primitive to the start of the next, with the element held during a transfer. ``connect_home``
is the search-time check that an element plan can be reached at all (its own inner connections,
home to its first primitive, its last primitive back home); ``plan_connections`` joins a whole
sequence once it is found. Both walk the skeleton of ``Process`` the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..model import Action, Frame
from .element_plan import ElementPlan
from .motions import joint_trajectory
from .processes import Process
from .scene import Held, Scene
from .templates import TEMPLATES
from .transit import TransitPlanner

# RRT budget (nominal s) per connection query while searching (measured on the Short Arch: 0.3 s
# rejects so many feasible candidates that the search backtracks 200 times; 1 s solves it without)
HOME_BUDGET = 1.0


@dataclass
class ConnectionFailure:
    """Which connection of a sequence failed: its step (index in the sequence), element, template, why."""

    step: int
    element: int
    template: str
    reason: str
    to_home: bool = False

    def as_dict(self) -> dict:
        return {"element": self.element, "template": self.template, "reason": self.reason, "to_home": self.to_home}


@dataclass
class Connections:
    """Actions per step (the skeleton's templates in order, the last step ending back home), or the failure,
    or ``interrupted`` (``should_stop`` said so between two queries: no failure, nothing rejected)."""

    actions: Optional[list[list[Action]]]
    failure: Optional[ConnectionFailure] = None
    interrupted: bool = False


class Connector:
    """Plans the connections of ``process``'s skeleton with ``transit``; ``reject(plan)`` is told
    about element plans a connection could not reach."""

    def __init__(self, process: Process, transit: TransitPlanner, joint_names: tuple[str, ...],
                 reject: Callable[[ElementPlan], None]) -> None:
        self.process = process
        self.transit = transit
        self.home = transit.home
        self.joint_names = joint_names
        self.reject = reject

    def connect_home(self, ep: ElementPlan, built: frozenset, budget: float) -> bool:
        """Are the element plan's own connections (e.g. transfer from pick to place), home to its first
        primitive and its last primitive back home (the element built) all feasible with ``built``?

        Configurations connected to home are connected to each other, so the sequence's transits
        later join primitives this check has linked to home (often the very same queries, cached).
        A plan that fails is rejected. The paths are checked at the planning spacing only: none goes
        into a plan as it is, and a connection of the plan that asks the same query gets it re-checked
        finely then (``TransitPlanner.plan``'s ``fine``).
        """
        if not self._connect_home(ep, built, budget):
            self.reject(ep)
            return False
        return True

    def _connect_home(self, ep: ElementPlan, built: frozenset, budget: float) -> bool:
        sk, proc, plan = self.process.skeleton, self.process, self.transit.plan
        prims = [i for i, t in enumerate(sk) if not TEMPLATES[t].connection]
        if not prims:
            return True
        first, last = sk[prims[0]], sk[prims[-1]]
        e = ep.element
        for i in range(prims[0] + 1, prims[-1]):  # connections inside the element's own skeleton
            t = TEMPLATES[sk[i]]
            if not t.connection:
                continue
            before, after = proc.previous_primitive(i), proc.next_primitive(i)
            if plan(ep.end_of(before), ep.start_of(after), Scene(built, ep.held(t.holding)), budget,
                    leave=ep.leaving(before), arrive=ep.arriving(after), fine=False) is None:
                return False
        # from home to the first primitive (nothing held unless the skeleton's lead-in holds)
        lead = TEMPLATES[sk[prims[0] - 1]] if prims[0] > 0 else None
        q0 = ep.start_of(first)
        if lead is not None and not np.allclose(q0, self.home):
            if plan(self.home, q0, Scene(built, ep.held(lead.holding)), budget, arrive=ep.arriving(first),
                    fine=False) is None:
                return False
        # from the last primitive back home, the element now built
        q1 = ep.end_of(last)
        if not np.allclose(q1, self.home):
            if plan(q1, self.home, Scene(built | {e}), budget, leave=ep.leaving(last), fine=False) is None:
                return False
        return True

    def plan_connections(self, sequence: list[int], plans: dict[int, ElementPlan],
                         should_stop: Optional[Callable[[], bool]] = None) -> Connections:
        """Transit/transfer actions joining the element plans in construction order, from and back to home.

        On failure the element plan the failed connection leads to (or leaves) is rejected.
        ``should_stop()`` is asked before every query (a cancelled portfolio member or batch stops
        here too, not only in the search); once true, the result is ``interrupted``.
        """
        stop = should_stop or (lambda: False)
        sk = self.process.skeleton
        q = self.home.copy()
        leave = None
        out: list[list[Action]] = []
        for k, e in enumerate(sequence):
            ep = plans[e]
            built = frozenset(sequence[:k])
            acts: list[Action] = []
            for i, name in enumerate(sk):
                tpl = TEMPLATES[name]
                if not tpl.connection:
                    acts.extend(a for a in ep.actions if a.template == name)
                    q = ep.end_of(name)
                    leave = ep.leaving(name)
                    continue
                nxt = self.process.next_primitive(i)
                q_to = ep.start_of(nxt) if nxt is not None else self.home
                if stop():
                    return Connections(None, interrupted=True)
                act, why = self._connect(name, q, q_to, Scene(built, ep.held(tpl.holding)), leave, ep.arriving(nxt))
                if act is None:
                    self.reject(ep)
                    return Connections(None, ConnectionFailure(k, e, name, why))
                acts.append(act)
                q = q_to
            out.append(acts)
        if sequence:
            if stop():
                return Connections(None, interrupted=True)
            act, why = self._connect("transit", q, self.home, Scene(frozenset(sequence)), leave, None, home=True)
            if act is None:
                self.reject(plans[sequence[-1]])
                return Connections(None, ConnectionFailure(len(sequence) - 1, sequence[-1], "transit", why, True))
            out[-1].append(act)
        return Connections(out)

    def _connect(self, name: str, q_from, q_to, scene: Scene, leave, arrive, home: bool = False
                 ) -> tuple[Optional[Action], str]:
        st: dict = {}
        path = self.transit.plan(q_from, q_to, scene, stats=st, leave=leave, arrive=arrive)
        if path is None:
            return None, st.get("status", "")
        held: Optional[Held] = scene.held
        return Action(template=name, trajectory=joint_trajectory(self.joint_names, path),
                      grasp=None if held is None else Frame.from_matrix(held.T_tcp_bar),
                      attached=None if held is None else held.element, tool_on=held is not None,
                      parameters={"to_home": True} if home else {}), ""
