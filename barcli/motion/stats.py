"""Counters of the motion services (IK calls, RRT queries, collision checks, cache use, seconds per activity)."""

from __future__ import annotations

import time
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass, field


@dataclass
class MotionStats:
    """Counters shared by the motion services of one planner; ``time_in`` in seconds per activity."""

    ik_calls: int = 0
    motion_queries: int = 0
    collision_checks: int = 0
    element_queries: int = 0
    cache_hits: int = 0
    cache_rechecks: int = 0
    fixed_hits: int = 0  # configurations found colliding whatever is built without a query (remembered)
    time_in: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict:
        out = {k: getattr(self, k) for k in ("ik_calls", "motion_queries", "collision_checks", "element_queries",
                                              "cache_hits", "cache_rechecks", "fixed_hits")}
        out["time_in"] = {k: round(v, 6) for k, v in sorted(self.time_in.items())}
        return out

    @contextmanager
    def timer(self, name: str):
        """Add the wall time of a block to ``time_in[name]`` (s)."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.time_in[name] += time.perf_counter() - t0
