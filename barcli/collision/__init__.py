"""Collision checking in a PyBullet DIRECT world; the only package that imports pybullet.

```
from barcli.collision import CollisionWorld
with CollisionWorld(cell, network) as world:
    world.set_built(ids); world.attach(e, T_tcp_bar)
    world.set_built(ids, DeformedPoses(structural_model, network)(ids))   # bars where the FEA puts them
    world.is_free(q); world.segment_free(q1, q2); world.collisions(q)
```
"""

from .deformed import BarPose, BarStations, DeformedPoses
from .contact import (CLEAR, CONTACT_KINDS, CROSSING_ZONE, Contact, ContactKind, ContactRule, JointContacts,
                      crossing_contacts)
from .world import (
    PLANNER_MARGIN,
    DEFAULT_ANGLE_STEP,
    DEFAULT_RESOLUTION,
    NOZZLE_LINK,
    TOOL_LINK,
    CollisionWorld,
    PairDistance,
)

__all__ = ["BarPose", "CLEAR", "CONTACT_KINDS", "CROSSING_ZONE", "Contact", "ContactKind", "ContactRule", "CollisionWorld",
           "DEFAULT_ANGLE_STEP", "DEFAULT_RESOLUTION", "DeformedPoses", "JointContacts", "NOZZLE_LINK", "PLANNER_MARGIN",
           "PairDistance", "TOOL_LINK", "BarStations", "crossing_contacts"]
