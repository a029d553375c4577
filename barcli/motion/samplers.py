"""Candidate samplers of one design, cached per element: grasps of a bar, place-approach paths among its
neighbours, nozzle orientations (their clearances cached per element pair)."""

from __future__ import annotations

from typing import Optional

import numpy as np

from ..collision import PLANNER_MARGIN
from ..model import BarNetwork, PlanRequest, Tool
from .approach import ApproachPath, sample_approaches
from .extrude import OrientationSampler, ToolOrientation
from .grasps import Grasp, jaw_half_width, sample_grasps


class Samplers:
    """Grasps (per element) and approach paths (per element and built neighbours) of ``network``.

    ``tool``: the cell's tool; a gripper's jaw width keeps grasps clear of contacts.
    """

    def __init__(self, network: BarNetwork, request: PlanRequest, tool: Tool) -> None:
        self.network = network
        self.request = request
        self.neighbours: dict[int, set[int]] = network.neighbours()
        self.jaw = jaw_half_width(tool) if tool.kind == "gripper" else 0.0
        self.tool = tool
        self._orientations: dict = {}  # floor height -> OrientationSampler
        self._grasps: dict[int, list[Grasp]] = {}
        self._approaches: dict[tuple, list[ApproachPath]] = {}
        self._split: dict[tuple, tuple[list, list]] = {}  # approach waypoints, by path and final pose

    def grasps(self, element: int) -> list[Grasp]:
        """Grasps of the bar, most promising first."""
        if element not in self._grasps:
            self._grasps[element] = sample_grasps(self.network, element, self.request.grasp_clearance, jaw=self.jaw)
        return self._grasps[element]

    def approaches(self, element: int, built) -> list[ApproachPath]:
        """Place-approach paths of the bar with ``built`` standing (only its built neighbours matter)."""
        key = (element, frozenset(self.neighbours[element] & frozenset(built)))
        if key not in self._approaches:
            req = self.request
            self._approaches[key] = sample_approaches(self.network, element, key[1], req.approach_distance,
                                                      min_clearance=req.clearance * (1.0 + PLANNER_MARGIN),
                                                      insertion_length=req.insertion_length)
        return self._approaches[key]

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
