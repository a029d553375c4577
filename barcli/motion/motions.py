"""A checked joint path of a primitive (``Motion``) and how to turn it into a plan ``Action``.

A motion remembers how it must be checked: whether the element is held, which extra elements
stand (the just-placed bar during the retreat), and its phase's contact rule (``contact``; at its
first configuration and segment ``first_contact`` where that differs: the gripper opening around
the bar it placed). ``MotionPlanner.check_motion`` re-checks it with exactly those rules, at any
resolution.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from ..collision import CLEAR, Contact
from ..model import Action, Frame, JointTrajectory, JointTrajectoryPoint


@dataclass
class Motion:
    """Joint configurations of one phase of a primitive (``template``/``phase``), in order."""

    template: str
    phase: str
    configs: list[np.ndarray]
    held: bool = False
    tool_on: bool = False
    extra_obstacles: tuple[int, ...] = ()
    contact: Contact = CLEAR
    first_contact: Optional[Contact] = None
    parameters: dict = field(default_factory=dict)

    @property
    def start(self) -> np.ndarray:
        return self.configs[0]

    @property
    def end(self) -> np.ndarray:
        return self.configs[-1]


def joint_trajectory(joint_names: Sequence[str], configs: Sequence[np.ndarray]) -> JointTrajectory:
    """compas_fab-layout trajectory of the configurations, untimed (time_from_start 0: export times it)."""
    return JointTrajectory(joint_names=list(joint_names),
                           points=[JointTrajectoryPoint(joint_values=[float(v) for v in q]) for q in configs])


def to_action(motion: Motion, joint_names: Sequence[str], element: int, grasp_T: Optional[np.ndarray],
              direction: Optional[tuple[int, int]] = None) -> Action:
    """The plan ``Action`` of a motion (grasp stored as the bar frame in the TCP frame)."""
    params = {"phase": motion.phase, **motion.parameters}
    return Action(template=motion.template, trajectory=joint_trajectory(joint_names, motion.configs),
                  grasp=Frame.from_matrix(grasp_T) if (motion.held and grasp_T is not None) else None,
                  attached=element if motion.held else None, tool_on=motion.tool_on,
                  direction=direction, parameters=params)
