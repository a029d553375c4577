"""Element plans of one process, with their cache, failure memo and rejected choices.

A plan places the element where ``ctx.placed`` says (its design pose, or compensated: then only a
plan for the same placement is reused). A plan found against obstacles S stays collision-free against any subset of S, so a query with
``built`` a subset of S reuses it directly (not when built bars stand where their partial
structure's FEA puts them: fewer bars may sag more, so only the very sets it was checked against
count); otherwise a cached plan of the same element is
re-checked against ``built`` (cheaper than re-planning) and reused if it passes. A failure
against F is reused for any superset of F (obstacles only add collisions; the candidate
generators are deterministic). A plan rejected by its connections (``reject``) is dropped and
its sampled choice never offered again for that element, at any partial structure; asking
again with the same obstacles takes the next candidate of the same generator (``next()``).
"""

from __future__ import annotations

from typing import Iterator, Optional

import numpy as np

from .checker import CollisionService
from .context import ProcessContext
from .element_plan import Candidate, ElementPlan
from .motions import to_action
from .processes import Process
from .reach import ReachService
from .templates import TEMPLATES

MAX_CACHED_PER_ELEMENT = 4  # successful plans kept per element for re-checking


class ElementPlanner:
    """``plan(element, built)``: the process's element-specific primitives with obstacles ``built``."""

    def __init__(self, process: Process, ctx: ProcessContext, joint_names: tuple[str, ...]) -> None:
        self.process = process
        self.ctx = ctx
        self.stats = ctx.stats
        self.joint_names = joint_names
        self._plans: dict[int, list[ElementPlan]] = {}
        self._failures: dict[int, list[tuple[frozenset, bool, str, Optional[bytes]]]] = {}
        self._reasons: dict[int, str] = {}
        self._rejected: dict[int, set] = {}  # element -> sampled choices whose connections failed
        # the generator of each cached plan, by id(plan): (its query, generator); a rejected plan's
        # generator moves to _resume, where the next query with the same obstacles continues it
        self._origin: dict[int, tuple[tuple, Iterator[Candidate]]] = {}
        self._resume: dict[tuple, Iterator[Candidate]] = {}

    @property
    def collision(self) -> CollisionService:
        return self.ctx.collision

    @property
    def reach(self) -> ReachService:
        return self.ctx.reach

    def rejected(self, element: int) -> frozenset:
        """Choices of ``element`` rejected so far."""
        return frozenset(self._rejected.get(element, ()))

    def plan(self, element: int, built: frozenset, full_motion: bool = True) -> Optional[ElementPlan]:
        """An element plan with obstacles ``built`` (the element itself excluded), or None (see ``failure_reason``)."""
        built = frozenset(built) - {element}
        self.stats.element_queries += 1
        with self.stats.timer("element_cache"):
            pk = self._placement_key(element, built)
            hit = self._cached(element, built, full_motion, pk)
            if hit is not None:
                return hit
            for F, fm, why, fpk in self._failures.get(element, []):
                if F <= built and fm <= full_motion and fpk == pk:
                    self.stats.cache_hits += 1
                    self._reasons[element] = why
                    return None
        key = (element, built, full_motion)
        gen = self._resume.pop(key, None)
        if gen is None:
            rejected = self._rejected.setdefault(element, set())
            gen = iter(self.process.candidates(self.ctx, element, built, full_motion, rejected))
        with self.stats.timer(self.process.name):
            try:
                cand = next(gen)
            except StopIteration as stop:
                why = stop.value or "no candidate"
                self._failures.setdefault(element, []).append((built, full_motion, why, pk))
                self._reasons[element] = why
                return None
        ep = self._element_plan(element, built, full_motion, cand)
        ep.placement_key = pk
        self._origin[id(ep)] = (key, gen)
        plans = self._plans.setdefault(element, [])
        plans.insert(0, ep)
        for old in plans[MAX_CACHED_PER_ELEMENT:]:
            self._origin.pop(id(old), None)
        del plans[MAX_CACHED_PER_ELEMENT:]
        self._reasons.pop(element, None)
        return ep

    def reject(self, ep: ElementPlan) -> None:
        """Forget an element plan its connections could not reach; never offer its choice
        (grasp + place-approach, or nozzle axis + direction) for that element again."""
        choice = ep.parameters.get("choice")
        if choice is not None:
            self._rejected.setdefault(ep.element, set()).add(choice)
        plans = self._plans.get(ep.element, [])
        self._plans[ep.element] = [p for p in plans if p is not ep]
        origin = self._origin.pop(id(ep), None)
        if origin is not None:  # asked again with the same obstacles: the generator goes on past it
            self._resume[origin[0]] = origin[1]
        # failures found before the rejection stay failures

    def failure_reason(self, element: int) -> str:
        """Why the last ``plan`` of this element failed ("" if it did not)."""
        return self._reasons.get(element, "")

    def _placement_key(self, element: int, built: frozenset) -> Optional[bytes]:
        """Where the element is placed onto ``built`` (None: its design pose, whatever is built)."""
        ctx = self.ctx
        if ctx.placement is None:
            return None
        starts = [None] + list(ctx.network.bar(element).nodes or ())
        return b"".join(np.round(ctx.placed(element, built, s), 9).tobytes() for s in starts)

    def _cached(self, element: int, built: frozenset, full_motion: bool, pk: Optional[bytes] = None
                ) -> Optional[ElementPlan]:
        plans = [p for p in self._plans.get(element, []) if p.full_motion >= full_motion and p.placement_key == pk]
        deformed = self.collision.deformed
        for p in plans:
            if (built in p.free_in) if deformed else (built <= p.built):
                self.stats.cache_hits += 1
                return p
        for p in plans:
            self.stats.cache_rechecks += 1
            if not any(self.collision.check_motion(m, element, p.grasp_T, built, endpoints_only=not p.full_motion)
                       or (p.full_motion and self.collision.verify_motion(m, element, p.grasp_T, built))
                       for m in p.motions):
                p.built = p.built | built  # now known free against both
                p.free_in.add(built)
                self.stats.cache_hits += 1
                return p
        return None

    def _element_plan(self, element: int, built: frozenset, full_motion: bool, cand: Candidate) -> ElementPlan:
        grasp_T = None if cand.grasp is None else cand.grasp.T_tcp_bar
        actions = [to_action(m, self.joint_names, element, grasp_T,
                             cand.direction if TEMPLATES[m.template].phase(m.phase).traces else None)
                   for m in cand.motions]
        for a in actions:
            a.parameters.update({k: v for k, v in cand.parameters.items() if k not in a.parameters})
            if not full_motion:
                a.parameters["full_motion"] = False
        confs: dict = {}
        dirs: dict = {}
        direction = self.reach.tcp_direction
        for m in cand.motions:
            if m.template not in confs:
                confs[m.template] = (m.start, m.end)
                dirs[m.template] = (direction(m.configs[:2]), None)
            confs[m.template] = (confs[m.template][0], m.end)
            dirs[m.template] = (dirs[m.template][0], direction(m.configs[-2:]))
        return ElementPlan(element, actions, cand.motions, confs, dirs, cand.grasp, cand.direction, built,
                           full_motion, dict(cand.parameters), planned_in=built, free_in={built})
