"""The process registry: a process is its action templates, plan skeleton, tool kind and candidate generator.

``candidates(ctx, element, built, full_motion, rejected)`` is a generator of ``Candidate`` values
for constructing ``element`` with ``built`` standing, best first, skipping sampled choices in
``rejected`` (read lazily: choices rejected later are skipped too). The element planner takes one
with ``next()``; taking the next after a rejected one continues where the generator stopped.
When it is exhausted, its return value (``StopIteration.value``) says why nothing (more) works.
With ``full_motion`` False only the end poses of each phase are solved and checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Generator, Optional

from ...errors import PlanningError
from ...model.names import PROCESS_NAMES, TOOL_KINDS, ProcessTraits, register_process_traits
from ...model.request import PlanRequest
from ..context import ProcessContext
from ..element_plan import Candidate
from ..templates import TEMPLATES, ActionTemplate, register_template

CandidateGenerator = Callable[[ProcessContext, int, frozenset, bool, set], Generator[Candidate, None, str]]


@dataclass(frozen=True)
class Process:
    """One construction process.

    ``skeleton``: template names per element, in order (Huang et al.'s plan skeleton);
    ``templates``: the templates it declares (registered with it; shared ones like transit may be
    named in the skeleton without being declared); ``tool_kind``: the ``Tool.kind`` it needs;
    ``jaws``: that tool grips the bar between jaws (fingers), so grasps keep the jaw half-width
    clear of the bar's contacts.
    """

    name: str
    skeleton: tuple[str, ...]
    tool_kind: str
    candidates: CandidateGenerator
    templates: tuple[ActionTemplate, ...] = ()
    jaws: bool = False

    def template(self, name: str) -> ActionTemplate:
        return TEMPLATES[name]

    def _phases(self):
        return (p for t in self.skeleton for p in TEMPLATES[t].phases)

    @property
    def nozzle(self) -> bool:
        """A phase's contact is "nozzle": the tool's nozzle tip touches the element it prints, and elements
        crossing closer than their radii fuse there (touching by design, ``barcli.collision.contact``)."""
        return any("nozzle" in (p.contact, p.first_contact) for p in self._phases())

    @property
    def from_node(self) -> bool:
        """A phase traces the element from a node (``Phase.traces``): fit-up and compensation start from
        that node (``barcli.fea.fitup``), not from the joints' contact points."""
        return any(p.traces for p in self._phases())

    @property
    def traits(self) -> ProcessTraits:
        """These declarations as plain data, for the layers below motion (``barcli.model.names``)."""
        return ProcessTraits(self.tool_kind, jaws=self.jaws, nozzle=self.nozzle, from_node=self.from_node)

    @property
    def primitives(self) -> list[str]:
        """The element-specific (non-connection) templates, in skeleton order."""
        return [t for t in self.skeleton if not TEMPLATES[t].connection]

    def next_primitive(self, i: int) -> Optional[str]:
        """The first primitive after skeleton position ``i`` (None: none, the element's plan ends)."""
        return next((t for t in self.skeleton[i + 1:] if not TEMPLATES[t].connection), None)

    def previous_primitive(self, i: int) -> Optional[str]:
        """The last primitive before skeleton position ``i``."""
        return next((t for t in reversed(self.skeleton[:i]) if not TEMPLATES[t].connection), None)


PROCESSES: dict[str, Process] = {}


def register_process(process: Process) -> Process:
    """Add (or replace) a process: registers its templates, its name and tool kind as names documents
    may use and its ``traits`` (``barcli.model.names``); every skeleton name must be a template, every phase's
    ``speed_cap`` a ``PlanRequest`` field."""
    for t in process.templates:
        caps = [p.speed_cap for p in t.phases if p.speed_cap is not None and p.speed_cap not in PlanRequest.model_fields]
        if caps:
            raise ValueError(f"template {t.name!r} caps a speed with {', '.join(caps)}, not PlanRequest fields")
    for t in process.templates:
        register_template(t)
    unknown = [t for t in process.skeleton if t not in TEMPLATES]
    if unknown:
        raise ValueError(f"skeleton {process.name!r} names unregistered templates: {', '.join(unknown)}")
    PROCESSES[process.name] = process
    PROCESS_NAMES.register(process.name)
    TOOL_KINDS.register(process.tool_kind)
    register_process_traits(process.name, process.traits)
    return process


def get_process(name: str) -> Process:
    """The registered process ``name``; PlanningError naming the known ones otherwise."""
    try:
        return PROCESSES[name]
    except KeyError:
        raise PlanningError(f"no plan skeleton for process {name!r} (known: {', '.join(sorted(PROCESSES))})") \
            from None
