"""Collision checking in a PyBullet DIRECT world; the only package that imports pybullet.

```
from barcli.collision import CollisionWorld
with CollisionWorld(cell, network) as world:
    world.set_built(ids); world.attach(e, T_tcp_bar)
    world.set_built(ids, DeformedPoses(structural_model, network)(ids))   # bars where the FEA puts them
    world.is_free(q); world.segment_free(q1, q2); world.collisions(q)
```
"""

from .deformed import BarPose, DeformedPoses, bar_poses
from .world import (
    DEFAULT_ANGLE_STEP,
    DEFAULT_RESOLUTION,
    PENETRATION_TOLERANCE,
    CollisionWorld,
)

__all__ = ["BarPose", "CollisionWorld", "DeformedPoses", "bar_poses", "DEFAULT_ANGLE_STEP", "DEFAULT_RESOLUTION", "PENETRATION_TOLERANCE"]
