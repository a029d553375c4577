"""The motion planner of one cell, design and request: the motion services wired for one process.

``MotionPlanner`` builds the services once (kinematics, collision world and ``CollisionService``,
``ReachService``, ``Samplers``, ``TransitPlanner``), the process's ``ElementPlanner`` and its
``Connector``, and implements ``Constructability`` for the search.

Collision-check spacing: the collision layer's 1 cm / 1 deg, scaled down with the thinnest bar
(``resolution`` = 2 x radius, at least 1 mm: 1.5 mm for 0.75 mm extrusion bars); accepted
motions are re-checked ``FINE`` times finer. A plan's checker should use ``resolution`` and
``angle_step`` (or finer).
"""

from __future__ import annotations

from typing import Callable, Optional, Sequence

import numpy as np

from ..collision import (DEFAULT_ANGLE_STEP, DEFAULT_RESOLUTION, CollisionWorld, ContactRule, DeformedPoses,
                         crossing_contacts)
from ..errors import PlanningError
from ..model import BarNetwork, PlanRequest, RobotCell
from ..robot import RobotKinematics
from .checker import CollisionService
from .connections import HOME_BUDGET, Connections, Connector
from .context import ProcessContext
from .element_plan import ElementPlan
from .elements import ElementPlanner
from .motions import Motion
from .processes import get_process
from .reach import ReachService
from .samplers import Samplers
from .scene import Scene, held_by
from .stats import MotionStats
from .transit import TransitPlanner

MIN_RESOLUTION = 0.001  # m, finest collision-check spacing the planner uses


class MotionPlanner:
    """Plans the robot motions of a process's plan skeleton in one cell (context manager).

    ``kin`` / ``world``: share an existing kinematics / collision world (the caller keeps owning it).
    ``structure``: the design's structural model (``barcli.fea.StructuralModel``); with the request's
    ``deformed_collision`` every scene's built bars stand where its FEA puts them.
    ``placement(element, built, start_node)`` -> 4x4: where an element is placed onto ``built`` as a
    rigid motion of its design pose (``barcli.fea.Compensations`` for ``compensate_deflection``;
    None: the design pose).
    """

    def __init__(self, cell: RobotCell, network: BarNetwork, request: Optional[PlanRequest] = None,
                 kin: Optional[RobotKinematics] = None, world: Optional[CollisionWorld] = None, seed: int = 0,
                 structure=None, placement=None) -> None:
        self.cell = cell
        self.network = network
        self.request = request or PlanRequest()
        self.process = get_process(self.request.process)
        self.kin = kin if kin is not None else RobotKinematics.from_cell(cell)
        self._owns_world = world is None
        rule = ContactRule.of(self.request)
        if world is not None and world.rule != rule:
            raise PlanningError(f"the shared collision world keeps {world.rule}, the request asks for {rule}")
        self.world = world if world is not None else CollisionWorld(cell, network, kinematics=self.kin, rule=rule)
        self.seed = int(seed)
        self.joint_names = tuple(self.kin.joint_names)
        self.home = np.array(self.kin.home, dtype=float)
        # collision-check spacing: the collision layer's default (1 cm, 1 deg), finer for thin bars
        # (desk-scale extrusion: 1.5 mm bars pass within a millimetre of the nozzle)
        r_min = min(b.radius for b in network.bars)
        self.resolution = float(min(DEFAULT_RESOLUTION, max(MIN_RESOLUTION, 2.0 * r_min)))
        self.angle_step = float(DEFAULT_ANGLE_STEP * self.resolution / DEFAULT_RESOLUTION)
        self._conflicts: Optional[dict[int, str]] = None
        self.stats = MotionStats()
        self.poses = (DeformedPoses(structure, network)
                      if structure is not None and self.request.deformed_collision else None)
        self.collision = CollisionService(self.world, self.kin, self.stats, self.resolution, self.angle_step,
                                          poses=self.poses)
        self.reach = ReachService(self.kin, self.stats)
        self.transit = TransitPlanner(self.kin, self.reach, self.collision, self.stats,
                                      budget=self.request.rrt_time_limit, seed=self.seed)
        ctx = ProcessContext(network, cell, self.request, self.reach, self.collision,
                             Samplers(network, self.request, cell.tool), self.stats, placement=placement)
        self.elements = ElementPlanner(self.process, ctx, self.joint_names)
        self.connector = Connector(self.process, self.transit, self.joint_names, self.elements.reject)

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> "MotionPlanner":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the collision world if this planner created it."""
        if self._owns_world and self.world is not None:
            self.world.__exit__(None, None, None)
            self.world = None

    # -- Constructability -------------------------------------------------------------------
    def plan_element(self, element: int, built: frozenset, full_motion: bool = True) -> Optional[ElementPlan]:
        """The skeleton's element-specific primitives with obstacles ``built``, or None (see ``failure_reason``)."""
        return self.elements.plan(element, built, full_motion)

    def connect_home(self, plan: ElementPlan, built: frozenset) -> bool:
        """Inner connections, home -> first primitive and last primitive -> home feasible with ``built``
        (RRT budget ``HOME_BUDGET``, at most the request's); False rejects the plan."""
        return self.connector.connect_home(plan, frozenset(built), min(HOME_BUDGET, self.request.rrt_time_limit))

    def plan_connections(self, sequence: list[int], plans: dict[int, ElementPlan],
                         should_stop: Optional[Callable[[], bool]] = None) -> Connections:
        """Transit/transfer actions joining the element plans in construction order, from and back to home
        (``should_stop()`` asked between queries: ``interrupted`` once true)."""
        return self.connector.plan_connections(sequence, plans, should_stop)

    def contact_conflicts(self) -> dict[int, str]:
        """Elements the design itself puts closer than ``clearance`` to a bar they are not joined to."""
        if self._conflicts is None:
            rule = self.world.rule
            out: dict[int, list[str]] = {}
            scale = rule.clearance / self.world.inflate if self.world.inflate > 0 else 1.0
            # a nozzle process (extrusion): filaments crossing closer than their radii fuse there, touching by design
            skip = crossing_contacts(self.network) if self.process.nozzle else ()
            for a, b, gap in self.world.design_conflicts(skip):
                why = (f"elements {a} and {b} are {gap * 1000:.3f} mm apart in the design and not joined: the one "
                       f"placed second cannot keep the clearance {rule.clearance * 1000:.3f} mm (the planner keeps "
                       f"{self.world.inflate * 1000:.3f} mm) at its final pose (join them, move them apart, or plan "
                       f"with a request clearance <= {max(gap * scale, 0.0):.6g} m)")
                out.setdefault(a, []).append(why)
                out.setdefault(b, []).append(why)
            self._conflicts = {e: "; ".join(w) for e, w in sorted(out.items())}
        return self._conflicts

    def failure_reason(self, element: int) -> str:
        """Why the last ``plan_element`` of this element failed ("" if it did not)."""
        return self.contact_conflicts().get(element) or self.elements.failure_reason(element)

    def counters(self) -> dict[str, int]:
        out = {"ik_calls": self.stats.ik_calls, "motion_queries": self.stats.motion_queries}
        if self.poses is not None:
            out["deformed_structures"] = self.poses.computed
        return out

    # -- direct use (benchmarks, tests) -----------------------------------------------------
    def statistics(self) -> dict:
        """Plain-dict statistics (ik_calls, motion_queries, collision_checks, time per activity in s)."""
        return self.stats.as_dict()

    def reject(self, plan: ElementPlan) -> None:
        """Forget an element plan and never offer its sampled choice for that element again."""
        self.elements.reject(plan)

    def plan_transit(self, q_from: np.ndarray, q_to: np.ndarray, built, held_T: Optional[np.ndarray] = None,
                     element: Optional[int] = None, budget: Optional[float] = None, stats: Optional[dict] = None,
                     leave=None, arrive=None) -> Optional[list[np.ndarray]]:
        """Transit (or, with ``element`` held by ``held_T``, transfer) path with obstacles ``built``; see ``TransitPlanner``."""
        held = held_by(element, held_T) if element is not None else None
        return self.transit.plan(q_from, q_to, Scene(frozenset(built), held), budget, stats, leave, arrive)

    def check_motion(self, motion: Motion, element: int, grasp_T: Optional[np.ndarray], built,
                     resolution: Optional[float] = None, angle_step: Optional[float] = None,
                     endpoints_only: bool = False) -> str:
        """Why ``motion`` is not collision-free against ``built`` ("" if it is); see ``CollisionService``."""
        return self.collision.check_motion(motion, element, grasp_T, built, resolution, angle_step, endpoints_only)

    def segment_free(self, qa: Sequence[float], qb: Sequence[float], scene: Scene, resolution: Optional[float] = None,
                     angle_step: Optional[float] = None) -> bool:
        """Is the joint segment free in ``scene``?"""
        return self.collision.checker(scene).segment_free(np.asarray(qa), np.asarray(qb), resolution, angle_step)
