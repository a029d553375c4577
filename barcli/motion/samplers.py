"""Candidate samplers of one design, cached per element: grasps of a bar, place-approach paths among its
neighbours, nozzle orientations (their clearances cached per element pair).

Place approaches are generated once per element and built neighbours (design geometry only) and
filtered per place where those neighbours stand: their design poses, or where the FEA of the partial
structure puts them (``deformed_collision``: the same ``barcli.collision.BarPose`` the collision world
stands them on, so a candidate whose start or insertion start lies within the clearance of a sagged
neighbour is dropped before any IK).
"""

from __future__ import annotations

from typing import Mapping, Optional

import numpy as np

from ..collision import PLANNER_MARGIN
from ..model import BarNetwork, PlanRequest, Tool
from ..model.names import tool_traits
from .approach import ApproachCandidates, ApproachPath, approach_candidates, rank_approaches
from .extrude import OrientationSampler, ToolOrientation
from .grasps import Grasp, jaw_half_width, sample_grasps

POSED_APPROACHES = 256  # filtered approach lists kept for posed (deformed) neighbours, the oldest dropped first


class Samplers:
    """Grasps (per element) and approach paths (per element and built neighbours) of ``network``.

    ``tool``: the cell's tool; when a process declares its kind grips with ``jaws`` (a gripper), the jaw
    width keeps grasps clear of contacts.
    """

    def __init__(self, network: BarNetwork, request: PlanRequest, tool: Tool) -> None:
        self.network = network
        self.request = request
        self.neighbours: dict[int, set[int]] = network.neighbours()
        self.jaw = jaw_half_width(tool) if tool_traits(tool.kind).jaws else 0.0
        self.tool = tool
        self._orientations: dict = {}  # floor height -> OrientationSampler
        self._grasps: dict[int, list[Grasp]] = {}
        self._approach_sets: dict[tuple, ApproachCandidates] = {}  # (element, built neighbours) -> unfiltered
        self._approaches: dict[tuple, list[ApproachPath]] = {}  # ... and where they stand -> filtered, ordered
        self._posed_keys: list[tuple] = []  # keys of posed entries, oldest first
        self.approach_queries = 0  # approaches() calls
        self.approach_rankings = 0  # of which filtered afresh (the others: cache hits)
        self._split: dict[tuple, tuple[list, list]] = {}  # approach waypoints, by path and final pose

    def grasps(self, element: int) -> list[Grasp]:
        """Grasps of the bar, most promising first."""
        if element not in self._grasps:
            self._grasps[element] = sample_grasps(self.network, element, self.request.grasp_clearance, jaw=self.jaw)
        return self._grasps[element]

    def approaches(self, element: int, built, poses: Optional[Mapping] = None,
                   T_final: Optional[np.ndarray] = None) -> list[ApproachPath]:
        """Place-approach paths of the bar with ``built`` standing (only its built neighbours matter).

        ``poses`` (element -> ``barcli.collision.BarPose``, e.g. ``DeformedPoses(built)``): the neighbours
        stand there (None: at their design poses); with poses, ``T_final`` (4x4, None: the design pose) is
        where the bar is placed. Cached per element, built neighbours, their poses and ``T_final``.
        """
        nb = frozenset(self.neighbours[element] & frozenset(built))
        base = (element, nb)
        key: tuple = base
        posed = sorted(j for j in nb if poses and poses.get(j) is not None)
        if posed:
            key = base + (b"".join(np.asarray(v, dtype=float).tobytes() for j in posed
                                   for v in (poses[j].start, poses[j].end, poses[j].grow)),
                          None if T_final is None else np.asarray(T_final, dtype=float).tobytes())
        else:
            poses, T_final = None, None
        self.approach_queries += 1
        got = self._approaches.get(key)
        if got is None:
            req = self.request
            cs = self._approach_sets.get(base)
            if cs is None:
                cs = self._approach_sets[base] = approach_candidates(self.network, element, nb, req.approach_distance,
                                                                     insertion_length=req.insertion_length)
            got = rank_approaches(self.network, cs, req.clearance * (1.0 + PLANNER_MARGIN), poses, T_final)
            if posed:  # one per partial structure: bounded (a query asks once per grasp, consecutively)
                self._posed_keys.append(key)
                if len(self._posed_keys) > POSED_APPROACHES:
                    self._approaches.pop(self._posed_keys.pop(0), None)
            self._approaches[key] = got
            self.approach_rankings += 1
        return got

    def approach_waypoints(self, path: ApproachPath, T_final, half_length: float, insertion_length: float,
                           linear_step: float, angular_step: float) -> tuple[list, list]:
        """``path.split_poses`` (bar poses of the approach and of the insertion), computed once per path and
        final pose (m, rad): the same for every grasp, final configuration and partial structure that asks."""
        key = tuple(np.asarray(v, dtype=float).tobytes() for v in (path.offset, path.rotvec, T_final)) + \
            (float(half_length), float(insertion_length), float(linear_step), float(angular_step))
        got = self._split.get(key)
        if got is None:
            got = self._split[key] = path.split_poses(T_final, half_length, insertion_length, linear_step,
                                                      angular_step)
        return got

    def orientations(self, element: int, built, floor_z: Optional[float] = None) -> list[ToolOrientation]:
        """Nozzle orientations of the element with ``built`` standing, most clearance first (``sample_orientations``)."""
        sampler = self._orientations.get(floor_z)
        if sampler is None:
            sampler = self._orientations[floor_z] = OrientationSampler(self.network, self.tool, floor_z)
        return sampler.sample(element, built)
