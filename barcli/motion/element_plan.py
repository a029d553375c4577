"""An element plan: the element-specific primitives of one element, ready to be joined by transit/transfer.

Process candidate generators yield ``Candidate`` values (motions in skeleton order, grasp,
parameters); the element planner turns an accepted one into an ``ElementPlan`` with its actions.
Connections read a plan only through its methods (``start_of``, ``end_of``, ``leaving``,
``arriving``, ``held``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..model import Action
from .grasps import Grasp
from .motions import Motion
from .scene import Held


@dataclass
class Candidate:
    """One way to construct an element: the primitives' motions in skeleton order, the grasp (None
    when nothing is held, e.g. extrusion), the extrusion direction, and parameters; ``parameters
    ["choice"]`` identifies its sampled choices (a rejected choice is never offered again)."""

    motions: list[Motion]
    grasp: Optional[Grasp] = None
    direction: Optional[tuple[int, int]] = None
    parameters: dict = field(default_factory=dict)


@dataclass
class ElementPlan:
    """The element-specific primitives of one element.

    ``actions`` are the primitives' actions in skeleton order (e.g. pick approach/retreat, place
    approach/retreat); ``built``: obstacles it is known to be free against (with any subset of them
    at their design poses); ``planned_in``: the obstacles it was planned with; ``free_in``: every
    set of obstacles it was checked against; ``placement_key``: where it places the element (None:
    the design pose; compensated placements depend on the partial structure).
    """

    element: int
    actions: list[Action]
    motions: list[Motion] = field(repr=False)
    confs: dict[str, tuple[np.ndarray, np.ndarray]] = field(repr=False)
    dirs: dict[str, tuple[Optional[np.ndarray], Optional[np.ndarray]]] = field(repr=False)
    grasp: Optional[Grasp] = None
    direction: Optional[tuple[int, int]] = None
    built: frozenset = frozenset()
    full_motion: bool = True
    parameters: dict = field(default_factory=dict)
    planned_in: frozenset = frozenset()
    free_in: set = field(default_factory=set)
    placement_key: Optional[bytes] = None

    @property
    def start_conf(self) -> np.ndarray:
        return self.motions[0].start

    @property
    def end_conf(self) -> np.ndarray:
        return self.motions[-1].end

    @property
    def grasp_T(self) -> Optional[np.ndarray]:
        """Bar frame in the TCP frame while held (None for extrusion)."""
        return None if self.grasp is None else self.grasp.T_tcp_bar

    def start_of(self, template: str) -> np.ndarray:
        """First configuration of the primitive ``template``."""
        return self.confs[template][0]

    def end_of(self, template: str) -> np.ndarray:
        """Last configuration of the primitive ``template``."""
        return self.confs[template][1]

    def arriving(self, template: Optional[str]) -> Optional[np.ndarray]:
        """World unit direction the TCP moves at the start of ``template`` (None: not moving / no template)."""
        return self.dirs.get(template, (None, None))[0] if template is not None else None

    def leaving(self, template: Optional[str]) -> Optional[np.ndarray]:
        """World unit direction the TCP moves at the end of ``template``."""
        return self.dirs.get(template, (None, None))[1] if template is not None else None

    def held(self, holding: bool = True) -> Optional[Held]:
        """The element as held by this plan's grasp during a holding template, else None."""
        return Held(self.element, self.grasp.T_tcp_bar) if (holding and self.grasp is not None) else None


def choice_key(*parts) -> tuple:
    """Hashable identity of a candidate's sampled choices (grasp, approach or nozzle axis, ...)."""
    out = []
    for p in parts:
        if isinstance(p, (int, np.integer)):
            out.append(int(p))
        else:
            out.append(tuple(round(float(v), 6) for v in np.ravel(p)))
    return tuple(out)
