"""What a process's candidate generator works with: the design, cell and request, and the motion services."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Optional

import numpy as np

from ..collision import CLEAR, Contact
from ..model import BarNetwork, PlanRequest, RobotCell
from .approach import ANGULAR_STEP, LINEAR_STEP
from .checker import CollisionService, SceneChecker
from .reach import ReachService
from .samplers import Samplers
from .scene import Held, Scene
from .stats import MotionStats


@dataclass(frozen=True)
class ProcessContext:
    """Services for planning one element's primitives; ``linear_step`` m, ``angular_step`` rad between waypoints."""

    network: BarNetwork
    cell: RobotCell
    request: PlanRequest
    reach: ReachService
    collision: CollisionService
    samplers: Samplers
    stats: MotionStats
    linear_step: float = LINEAR_STEP
    angular_step: float = ANGULAR_STEP
    placement: Optional[Callable[..., np.ndarray]] = None
    # what a candidate generator keeps across queries (by a key of its own), e.g. the candidates that
    # fail whatever is built; it must not change which candidates are feasible
    memo: dict = field(default_factory=dict, compare=False, repr=False)

    def placed(self, element: int, built, start_node: Optional[int] = None) -> np.ndarray:
        """4x4 rigid motion from the element's design pose to where it is placed onto ``built`` (identity,
        or the compensation ``placement(element, built, start_node)``: barcli.fea.Compensations)."""
        if self.placement is None:
            return np.eye(4)
        return np.asarray(self.placement(element, frozenset(built), start_node), dtype=float)

    def standing(self, built) -> Optional[Mapping]:
        """Where the bars of ``built`` stand for the collision service (element -> ``barcli.collision.BarPose``,
        from the FEA of that partial structure under ``deformed_collision``), None: at their design poses."""
        poses = self.collision.poses
        return None if poses is None else poses(frozenset(built))

    @property
    def home(self) -> np.ndarray:
        return self.reach.home

    def checker(self, built, held: Optional[Held] = None, contact: Contact = CLEAR) -> SceneChecker:
        """Collision function of the scene ``built`` standing, ``held`` in the tool, ``contact`` allowed."""
        return self.collision.checker(Scene(frozenset(built), held, contact))
