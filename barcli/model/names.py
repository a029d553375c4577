"""Names a document may give to plug-ins: processes, heuristics, tool kinds; and what a process declares.

The model layer cannot import motion or search, so those register the names of what they add here
(``barcli.motion.register_process``, ``barcli.search.heuristics.register_heuristic``), and a field
typed ``ProcessName``, ``HeuristicName`` or ``ToolKind`` accepts any registered name. A wrong name
is the same error as a closed ``Literal`` (``literal_error``, naming the registered names); the JSON
Schema lists the built-in names, which are registered from the start.

A registered process also leaves its ``ProcessTraits`` here (plain data, derived from its
declarations by ``barcli.motion.processes.Process.traits``), for the layers below motion that read
a design or a cell (``barcli.validate``): ``process_traits(name)``, ``tool_traits(kind)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, Optional

from pydantic import GetCoreSchemaHandler, GetJsonSchemaHandler
from pydantic_core import PydanticCustomError, core_schema


def alternatives(names: list[str]) -> str:
    """``'a', 'b' or 'c'``: pydantic's wording for the values a ``Literal`` allows."""
    quoted = [repr(n) for n in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


class NameRegistry:
    """The names registered for one kind of plug-in (``what``), the built-in ones first."""

    def __init__(self, what: str, builtins: tuple[str, ...]) -> None:
        self.what = what
        self.builtins = builtins
        self._names: list[str] = list(builtins)

    def register(self, name: str) -> None:
        """Accept ``name`` in documents from now on (registering twice is harmless)."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"a {self.what} name must be a non-empty string, got {name!r}")
        if name not in self._names:
            self._names.append(name)

    def unregister(self, name: str) -> None:
        """Stop accepting a plug-in's ``name`` (built-in names stay)."""
        if name in self._names and name not in self.builtins:
            self._names.remove(name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __iter__(self):
        """The registered names, at the time of iterating: argparse ``choices=`` a registry checks and
        lists (in ``--help``) the plug-ins registered when the command line is read."""
        return iter(tuple(self._names))

    def check(self, value: str) -> str:
        """``value`` when registered, else the error a ``Literal`` of the registered names gives."""
        if value not in self._names:
            raise PydanticCustomError("literal_error", "Input should be {expected}",
                                      {"expected": alternatives(self._names)})
        return value

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> core_schema.CoreSchema:
        return core_schema.no_info_after_validator_function(self.check, handler(source))

    def __get_pydantic_json_schema__(self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler) -> dict:
        return {"enum": list(self.builtins), "type": "string"}


PROCESS_NAMES = NameRegistry("process", ("assembly", "extrusion"))
HEURISTIC_NAMES = NameRegistry("heuristic", ("stiffplan", "z", "random", "dijkstra"))
TOOL_KINDS = NameRegistry("tool kind", ("gripper", "extruder"))


@dataclass(frozen=True)
class ProcessTraits:
    """What a registered process declares that the layers below motion read (``Process.traits``).

    ``tool_kind``: the ``Tool.kind`` it needs; ``jaws``: its tool grips the bar between jaws, so
    grasps keep the jaw half-width clear of the bar's contacts; ``nozzle``: a phase's contact is
    "nozzle" (the tool's nozzle tip touches the element it prints; elements crossing closer than
    their radii fuse there, touching by design); ``from_node``: a phase traces the element from a
    node (fit-up and compensation start from that node, not from the joints' contact points).
    """

    tool_kind: str
    jaws: bool = False
    nozzle: bool = False
    from_node: bool = False


#: the built-in processes' traits, known before ``barcli.motion`` is imported (a test checks they are
#: what the processes declare)
BUILTIN_TRAITS: dict[str, ProcessTraits] = {
    "assembly": ProcessTraits("gripper", jaws=True),
    "extrusion": ProcessTraits("extruder", nozzle=True, from_node=True),
}
PROCESS_TRAITS: dict[str, ProcessTraits] = dict(BUILTIN_TRAITS)


def register_process_traits(name: str, traits: ProcessTraits) -> None:
    """Record what the process ``name`` declares (``barcli.motion.register_process`` does)."""
    PROCESS_TRAITS[name] = traits


def process_traits(name: Optional[str]) -> ProcessTraits:
    """The traits of the registered process ``name``; none (all False) for None or an unregistered name."""
    found = PROCESS_TRAITS.get(name or "") if name in PROCESS_NAMES else None
    return found if found is not None else ProcessTraits("")


def tool_traits(kind: str) -> ProcessTraits:
    """What the registered processes that use tool ``kind`` declare of it: ``jaws`` / ``nozzle`` when one does."""
    used = [t for n, t in PROCESS_TRAITS.items() if n in PROCESS_NAMES and t.tool_kind == kind]
    return ProcessTraits(kind, jaws=any(t.jaws for t in used), nozzle=any(t.nozzle for t in used))


ProcessName = Annotated[str, PROCESS_NAMES]
HeuristicName = Annotated[str, HEURISTIC_NAMES]
ToolKind = Annotated[str, TOOL_KINDS]
