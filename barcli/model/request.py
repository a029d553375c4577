"""Plan request: the settings of one ``barcli plan`` run."""

from __future__ import annotations

from typing import Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .geometry import PositiveFloat
from .names import HeuristicName, ProcessName


class PlanRequest(BaseModel):
    """What to plan and how hard to try. Lengths in metres, times in seconds."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    process: ProcessName = "assembly"
    tolerance: PositiveFloat = Field(0.005, description="max nodal translation of every partial structure, m")
    heuristic: HeuristicName = "stiffplan"
    seed: int = Field(0, ge=0, le=2**32 - 1)
    time_limit: PositiveFloat = Field(600.0, description="whole search, s")
    max_backtracks: int = Field(100000, ge=0)
    motion: bool = Field(True, description="False: sequence + stiffness + end-pose IK/collision only")
    approach_distance: PositiveFloat = Field(0.07, description="linear approach/retreat at pick and place, m")
    retreat_distance: PositiveFloat = Field(0.07, description="m")
    deformed_collision: bool = Field(True, description="check robot, tool and held bar against every built bar "
                                     "where the FEA of the current partial structure puts it (a cylinder on its "
                                     "displaced chord, grown to contain the bent bar); False: at its design pose")
    compensate_deflection: bool = Field(False, description="place each element at the rigid least-squares fit of "
                                        "its contact points onto where the FEA of the partial structure before it "
                                        "has sagged its built neighbours' contacts (extrusion: print from the "
                                        "displaced start node), not at its design pose; trajectories go there")
    clearance: float = Field(0.001, ge=0, description="robot, tool and held bar keep at least this signed distance "
                             "from every built bar, obstacle and the floor, except where a phase's contact rule "
                             "allows contact by design, m")
    insertion_length: PositiveFloat = Field(0.01, description="the last stretch of a place approach (bar travel) in "
                                            "which the held bar may touch the bars it is joined to, m")
    contact_tolerance: float = Field(0.00005, ge=0, description="a held bar may sink into a joined bar this much "
                                     "deeper than the design's own overlap at their joint, m")
    grasp_clearance: float = Field(0.005, ge=0, description="grasps keep this clear of bar ends and contacts, m")
    rrt_time_limit: PositiveFloat = Field(5.0, description="RRT-Connect effort per transit/transfer query, nominal s: "
                                          "an iteration budget (160 per s), the same on any machine")
    speed_factor: PositiveFloat = Field(1.0, le=1.0, description="fraction of the robot's maximum joint speeds")
    extrusion_speed: PositiveFloat = Field(0.01, description="TCP speed while extruding, m/s")
    linear_speed: PositiveFloat = Field(0.05, description="TCP speed of approach/retreat motions, m/s")
    dwell: float = Field(0.0, ge=0, description="glue/epoxy dwell after placing, s")
    confirm_each_element: bool = Field(False, description="RAPID: operator confirmation before each element")
    elements: Optional[list[int]] = Field(None, description="plan only these elements (default: all)")

    @model_validator(mode="after")
    def _insertion_within_approach(self) -> "PlanRequest":
        if self.insertion_length >= self.approach_distance:
            raise ValueError(f"insertion_length {self.insertion_length} m must be shorter than approach_distance "
                             f"{self.approach_distance} m: the place approach starts clear of the joined bars")
        return self
