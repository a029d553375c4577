"""The structural side the search sees: a model of partial structures and a cached tolerance check."""

from __future__ import annotations

import time
from typing import Any, Optional, Protocol, Sequence

from .regression import StructureVerdict


class StructureResult(Protocol):
    """What a structural analysis of a partial structure says (``barcli.fea.FEAResult`` fits)."""

    feasible: bool
    max_displacement: float  # m
    node: Optional[int]
    reason: str


class StructureModel(Protocol):
    def analyze(self, elements: Sequence[int]) -> StructureResult: ...


class StructureChecker:
    """Tolerance check of partial structures (``tolerance`` m): the one cache of structure results per
    subset (the search asks again, it keeps none); counts checks (FEA runs, ``fea_checks``), estimate
    calls (``additions``) and their time."""

    def __init__(self, model: StructureModel, tolerance: float) -> None:
        self.model = model
        self.tolerance = tolerance
        self.cache: dict[frozenset, Any] = {}
        self.checks = 0
        self.estimates = 0       # calls of ``additions`` (one factorisation each)
        self.time = 0.0

    def result(self, elements: frozenset) -> StructureResult:
        r = self.cache.get(elements)
        if r is None:
            t0 = time.perf_counter()
            r = self.model.analyze(sorted(elements))
            self.time += time.perf_counter() - t0
            self.checks += 1
            self.cache[elements] = r
        return r

    def verdict(self, elements: frozenset) -> StructureVerdict:
        if not elements:
            return StructureVerdict(True)
        r = self.result(elements)
        if not r.feasible:
            return StructureVerdict(False, float("inf"), r.reason or "structurally infeasible")
        d = float(r.max_displacement)
        if d > self.tolerance:
            return StructureVerdict(False, d, f"max deformation {d * 1e3:.3f} mm at node {r.node} exceeds "
                                              f"tolerance {self.tolerance * 1e3:.3f} mm")
        return StructureVerdict(True, d)

    def additions(self, built: frozenset, candidates: Sequence[int]) -> Optional[dict[int, Optional[float]]]:
        """Estimated max displacement (m) of ``built`` plus each candidate, from one factorisation
        (None for a candidate the estimate does not decide); None when the model has no such estimate.
        Not cached: a ranking by the last bits checks the close candidates (``result``)."""
        fn = getattr(self.model, "additions", None)
        if fn is None:
            return None
        t0 = time.perf_counter()
        out = fn(built, candidates)
        self.time += time.perf_counter() - t0
        self.estimates += 1
        return out

    def stiffness_only(self, elements: frozenset) -> tuple[bool, float]:
        r = self.result(elements)
        return (bool(r.feasible), float(r.max_displacement) if r.feasible else float("inf"))
