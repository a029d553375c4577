"""The robot cell: what the cell *is* (robot, track, tool, pick station, obstacles).

Static description only; kinematic and collision working state lives in ``barcli.robot`` and
``barcli.collision`` objects made from it. Paths (URDF, meshes) resolve relative to the cell
file and may not leave its folder.
"""

from __future__ import annotations

from typing import Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .geometry import FiniteFloat, Frame, NonNegativeFloat, PositiveFloat, Vec3
from .names import ToolKind


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class RobotModel(_Model):
    """Which robot: a catalog model id (``robots/``), or a URDF (+ SRDF) path of the user's."""

    model: Optional[str] = Field(None, description="robot model id from the barcli catalog, e.g. abb_irb4600_40_255")
    urdf: Optional[str] = Field(None, description="path to a URDF, relative to the cell file")
    srdf: Optional[str] = Field(None, description="path to an SRDF, relative to the cell file")
    base_link: Optional[str] = None
    tool0_link: Optional[str] = Field(None, description="flange link the tool is mounted on")

    @model_validator(mode="after")
    def _one_source(self) -> "RobotModel":
        if not self.model and not self.urdf:
            raise ValueError("give a catalog robot 'model' or a 'urdf' path")
        return self


class Track(_Model):
    """A linear track carrying the robot (external axis), e.g. ABB IRBT 4004."""

    joint_name: str = "track"
    axis: Vec3 = Field((0.0, -1.0, 0.0), description="unit direction of positive travel, world frame")
    stroke: tuple[FiniteFloat, FiniteFloat] = Field((0.0, 3.6), description="travel limits, m")
    max_speed: PositiveFloat = Field(1.0, description="m/s")
    max_acceleration: PositiveFloat = Field(2.0, description="m/s^2")

    @model_validator(mode="after")
    def _stroke_ordered(self) -> "Track":
        if self.stroke[0] >= self.stroke[1]:
            raise ValueError("track stroke must be [min, max] with min < max")
        return self


class Box(_Model):
    """Box obstacle or tool part: ``frame`` at its centre, full ``size`` along its axes (m)."""

    kind: Literal["box"] = "box"
    name: str = ""
    frame: Frame = Frame()
    size: tuple[PositiveFloat, PositiveFloat, PositiveFloat]


class Cylinder(_Model):
    """Cylinder along the frame's z axis, centred at its origin."""

    kind: Literal["cylinder"] = "cylinder"
    name: str = ""
    frame: Frame = Frame()
    radius: PositiveFloat
    height: PositiveFloat


class Mesh(_Model):
    """Mesh obstacle or tool part from an OBJ/STL file (relative to the cell file), in metres."""

    kind: Literal["mesh"] = "mesh"
    name: str = ""
    frame: Frame = Frame()
    path: str
    scale: PositiveFloat = 1.0


Shape = Union[Box, Cylinder, Mesh]


class Tool(_Model):
    """End effector mounted on the flange: gripper (assembly) or extruder (spatial extrusion)."""

    kind: ToolKind
    name: str = ""
    tcp_frame: Frame = Field(description="TCP in the flange (tool0) frame")
    mass: NonNegativeFloat = Field(1.0, description="kg, for RAPID tooldata")
    cog: Vec3 = Field((0.0, 0.0, 0.05), description="centre of gravity in tool0, m")
    collision: list[Shape] = Field(default_factory=list, description="geometry in the tool0 frame")
    signal_on: str = Field("", description="digital output that closes the gripper / starts extrusion")
    nozzle_tip: Optional[str] = Field(
        None, description="extruder: name of the collision shape that is the nozzle tip, the only tool part that "
                          "may touch the element being printed and the elements meeting at its current node")

    @model_validator(mode="after")
    def _nozzle_tip_is_a_shape(self) -> "Tool":
        if self.nozzle_tip is not None and self.nozzle_tip not in [s.name for s in self.collision]:
            names = ", ".join(repr(s.name) for s in self.collision if s.name) or "none named"
            raise ValueError(f"nozzle_tip {self.nozzle_tip!r} is not one of the tool's collision shapes ({names})")
        return self


class RobotCell(_Model):
    """A robot cell: robot on an optional track, one tool, pick station, obstacles."""

    name: str = ""
    robot: RobotModel
    base_frame: Frame = Field(Frame(), description="robot base (at track 0) in the world frame")
    track: Optional[Track] = None
    tool: Tool
    pick_station: Optional[Frame] = Field(
        None, description="frame (world) where a new bar is presented to the gripper, bar axis along x; "
                          "None: the bar is handed over at the home configuration")
    obstacles: list[Shape] = Field(default_factory=list)
    home: dict[str, FiniteFloat] = Field(default_factory=dict, description="joint name -> value (rad or m); missing: 0")
    joint_limits: dict[str, tuple[FiniteFloat, FiniteFloat]] = Field(
        default_factory=dict, description="overrides of URDF limits, joint name -> [lo, hi]")
    max_speeds: dict[str, PositiveFloat] = Field(default_factory=dict, description="overrides, rad/s or m/s")
    max_accelerations: dict[str, PositiveFloat] = Field(default_factory=dict, description="rad/s^2 or m/s^2")
    floor_z: Optional[FiniteFloat] = Field(None, description="height of a floor plane obstacle; None: no floor")
    meta: dict = Field(default_factory=dict)
