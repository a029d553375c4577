"""The Plan document barcli writes: sequence, per-element steps, trajectories, statistics.

Trajectories use compas_fab 2's ``JointTrajectory`` data layout (radians and metres).
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field

from .geometry import FiniteFloat, Frame, NonNegativeFloat
from .names import ProcessName


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Duration(_Model):
    """ROS-style duration, as compas_fab writes it."""

    secs: int = Field(ge=0)
    nsecs: int = Field(0, ge=0, lt=1_000_000_000)

    @property
    def seconds(self) -> float:
        return self.secs + self.nsecs * 1e-9

    @classmethod
    def from_seconds(cls, t: float) -> "Duration":
        ns = int(round(t * 1e9))
        return cls(secs=ns // 1_000_000_000, nsecs=ns % 1_000_000_000)


class JointTrajectoryPoint(_Model):
    joint_values: list[FiniteFloat]
    velocities: list[FiniteFloat] = Field(default_factory=list)
    accelerations: list[FiniteFloat] = Field(default_factory=list)
    time_from_start: Duration = Duration(secs=0)


class JointTrajectory(_Model):
    """compas_fab 2 ``JointTrajectory`` layout: joint names and timed joint values."""

    joint_names: list[str]
    points: list[JointTrajectoryPoint]
    start_configuration: Optional[dict] = None
    fraction: Optional[float] = None


class Action(_Model):
    """One action template instance of a step: its name, trajectory and parameters."""

    template: str = Field(description="transit | pick | transfer | place | extrude | ...")
    trajectory: Optional[JointTrajectory] = None
    grasp: Optional[Frame] = Field(None, description="bar frame in the TCP frame while held")
    attached: Optional[int] = Field(None, description="element held by the tool during this action")
    tool_on: Optional[bool] = Field(None, description="gripper closed / extruder on during this action")
    direction: Optional[tuple[int, int]] = Field(None, description="extrusion: from node, to node")
    duration: Optional[NonNegativeFloat] = None
    tcp_path: Optional[list[tuple[FiniteFloat, FiniteFloat, FiniteFloat]]] = Field(
        None, description="Cartesian primitives: the TCP position at every trajectory point, m, world frame")
    parameters: dict = Field(default_factory=dict)


class Step(_Model):
    """Construction of one element: the actions of the plan skeleton, and the partial structure after it."""

    index: int = Field(ge=0)
    element: int = Field(ge=0)
    actions: list[Action] = Field(default_factory=list)
    max_deformation: Optional[NonNegativeFloat] = Field(None, description="m, partial structure after this step")
    max_deformation_node: Optional[int] = None
    fit_up_gap: Optional[NonNegativeFloat] = Field(
        None, description="m, at placement: largest distance between the design position of a contact point "
                          "on an already-built neighbour (extrusion: of the start node) and where the partial "
                          "structure built before this step has sagged it to (FEA); 0 when the element touches "
                          "nothing built; None: not computed")
    max_displacement_near_robot: Optional[NonNegativeFloat] = Field(
        None, description="m: the largest displacement (largest nodal translation, FEA under self-weight) of a "
                          "built bar whose body comes within 0.2 m (signed distance) of a robot link, the tool or "
                          "the held bar at some configuration of this step's trajectories, sampled at the "
                          "planner's collision spacing (barcli.export.nearby); each action against its own partial "
                          "structure (without the element before its release, with it after); 0 when no built bar "
                          "comes that near; None: not computed")
    cycle_time: Optional[NonNegativeFloat] = Field(None, description="s")


class Statistics(_Model):
    wall_time: NonNegativeFloat = 0.0
    states_expanded: int = 0
    backtracks: int = 0
    fea_checks: int = 0
    ik_calls: int = 0
    motion_queries: int = 0
    time_in: dict[str, float] = Field(default_factory=dict, description="seconds per activity")
    extra: dict = Field(default_factory=dict)


class FailureReport(_Model):
    """Why no plan was found: what a designer needs to fix the design."""

    reason: str = ""
    unplaceable_elements: dict[str, str] = Field(default_factory=dict, description="element id -> why")
    infeasible_states: list[dict] = Field(default_factory=list)
    deepest_sequence: list[int] = Field(default_factory=list)


class Plan(_Model):
    """A construction plan: the build order and the robot motions for it."""

    status: Literal["solved", "failed", "interrupted", "partial"] = "solved"
    design: str = Field("", description="design name or file")
    cell: str = Field("", description="catalog name (barcli robots show) or cell file the plan was made for")
    design_sha256: Optional[str] = Field(None, description="content hash of the design document (barcli.model.content_hash)")
    cell_sha256: Optional[str] = Field(None, description="content hash of the robot cell, its files by content (barcli.api.cell_hash)")
    request_sha256: Optional[str] = Field(None, description="content hash of the plan request")
    process: ProcessName = "assembly"
    tolerance: Optional[NonNegativeFloat] = None
    clearance: Optional[NonNegativeFloat] = Field(
        None, description="m, the contact rule the plan was made under (PlanRequest.clearance); None: made before "
                          "barcli recorded it (checked with the defaults)")
    insertion_length: Optional[NonNegativeFloat] = Field(None, description="m, PlanRequest.insertion_length")
    contact_tolerance: Optional[NonNegativeFloat] = Field(None, description="m, PlanRequest.contact_tolerance")
    heuristic: str = ""
    seed: int = 0
    motion: bool = True
    compensate_deflection: Optional[bool] = Field(None, description="elements placed at the compensated pose "
                                                  "(barcli.fea.fitup.compensation), not the design pose (None: "
                                                  "not recorded, design pose)")
    deformed_collision: Optional[bool] = Field(None, description="planned with built bars where the FEA of each "
                                               "partial structure puts them (None: not recorded)")
    sequence: list[int] = Field(default_factory=list, description="element ids in construction order")
    steps: list[Step] = Field(default_factory=list)
    total_cycle_time: Optional[NonNegativeFloat] = None
    statistics: Statistics = Statistics()
    report: Optional[FailureReport] = None
    meta: dict = Field(default_factory=dict)
