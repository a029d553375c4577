"""The declared ``Phase`` of a plan action: what timing, RAPID, TCP paths and ``barcli check`` read.

Processes declare their action templates and phases (``barcli.motion.templates``); export never
tests template or process names, so a registered plug-in process is exported and checked like a
built-in one. A plan naming a template no registered process declares is refused with a clear
error (register its process first: ``barcli.motion.register_process``).
"""

from __future__ import annotations

from ..errors import ExportError
from ..model.plan import Action
from ..motion.templates import TEMPLATES, ActionTemplate, Phase


def action_template(action: Action, where: str = "") -> ActionTemplate:
    """The registered template of ``action``; ExportError naming the known ones otherwise."""
    from ..motion import processes  # noqa: F401  (registers the built-in processes' templates)

    template = TEMPLATES.get(action.template)
    if template is None:
        raise ExportError(f"action template {action.template!r} is not declared by any registered process "
                          f"(known: {', '.join(sorted(TEMPLATES))})", where=where)
    return template


def action_phase(action: Action, where: str = "") -> Phase:
    """The declared phase of ``action`` (its ``parameters["phase"]``; none or unknown: the template's first)."""
    return action_template(action, where).phase(action.parameters.get("phase"))
