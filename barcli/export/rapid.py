"""ABB RAPID export of a timed plan, for an IRC5 (``.mod``) or OmniCore (``.modx``) controller.

Output folder (copy it as a whole to the controller)::

    OUT/
      BARCLI_MAIN.mod       main module: tooldata, wobjdata, PROC main() running the element modules in order
      S0001_E0012.mod       one module per element (or per block of elements, ``elements_per_module``):
      S0002_E0007.mod       its joint targets (CONST jointtarget) and one PROC that builds it
      ...

On the controller: put the element modules in ``HOME:/barcli/<program>/`` (``program_dir``, the
``bcDir`` constant of the main module, ending in ``/``) and load ``BARCLI_MAIN.mod`` as the program
of task ``T_ROB1``. ``main`` loads each element module with ``Load \\Dynamic``, calls its procedure
late-bound (``%procName%;``) and unloads it with ``UnLoad``, so only one element's targets are in
program memory at a time and builds of thousands of elements fit.

Conventions: ``jointtarget`` robot axes in degrees (the URDF joint values map 1:1 to the ABB axes,
as with ROS-Industrial's abb_driver for the serial IRB 4600), the linear track as external axis
``eax_a`` in mm (the controller's track calibration must match the cell's track zero and direction),
unused external axes ``9E9``. Each motion is ``MoveAbsJ ... \\NoEOffs, v1000 \\T:=dt`` with ``dt``
the segment's duration from the time parameterisation; the speed argument is then ignored. Zones:
``z10`` between free-space waypoints, ``z1`` on Cartesian (approach/retreat/extrude) segments,
``fine`` at the end of every primitive (where the gripper closes/opens or the extruder switches).
Gripper close/open and extruder on/off are ``SetDO`` on ``cell.tool.signal_on`` (default
``doBcGripper`` / ``doBcExtruder``; define it in the controller's EIO configuration); the glue
dwell (``PlanRequest.dwell``) is a ``WaitTime`` before the gripper opens; with
``confirm_each_element`` the operator confirms each element on the FlexPendant (``TPReadFK``).

Steps are counted from 1 here, as the operator counts them (module ``S0001_...`` builds the first
element, comments and the FlexPendant say ``step 1``); ``Step.index`` in the plan JSON is 0-based.

Text rules: ASCII only (so ISO-8859-1 for IRC5 and UTF-8 for OmniCore give the same bytes),
identifiers at most 32 characters, strings at most 80, numbers in fixed-point notation (``9E9`` is
the only exponent, ABB's own marker for an unused axis), 2-space indentation, upper-case keywords,
as checked by ``rapidchecker`` with the repository's ``rapidchecker.toml``.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..errors import ExportError
from ..model.cell import RobotCell
from ..model.documents import write_atomic
from ..model.plan import Plan, Step
from .phases import action_phase, action_template

MAX_IDENT = 32
MAX_STRING = 80
UNUSED_AXIS = "9E9"
TIME_DECIMALS = 4  # \T resolution 0.1 ms; cumulative times are exact to this (see _durations)
VALUE_DECIMALS = 4  # 1e-4 deg, 1e-4 mm
DEFAULT_SIGNALS = {"gripper": "doBcGripper", "extruder": "doBcExtruder"}  # by tool kind; others: tool.signal_on
MAIN_MODULE = "BARCLI_MAIN"
TOOL_NAME = "tBarcli"
WOBJ_NAME = "wBarcli"
_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")


@dataclass(frozen=True)
class RapidOptions:
    """How to write the program. Times in s, zones are RAPID zonedata names."""

    controller: str = "irc5"  # "irc5" -> .mod ISO-8859-1, "omnicore" -> .modx UTF-8
    program_dir: str = "HOME:/barcli/"  # where the element modules live on the controller
    elements_per_module: int = 1
    free_zone: str = "z10"
    linear_zone: str = "z1"
    dwell: float = 0.0
    confirm_each_element: bool = False
    signal: Optional[str] = None  # overrides cell.tool.signal_on
    reposition_speed: str = "v200"

    @property
    def extension(self) -> str:
        return ".modx" if self.controller == "omnicore" else ".mod"

    @property
    def encoding(self) -> str:
        return "utf-8" if self.controller == "omnicore" else "iso-8859-1"


# ------------------------------------------------------------------------------------- formatting

def fmt_num(x: float, decimals: int = VALUE_DECIMALS) -> str:
    """Fixed-point RAPID number: no exponent, no trailing zeros, no ``-0``."""
    if not math.isfinite(x):
        raise ExportError(f"cannot write a non-finite number ({x}) to RAPID")
    s = f"{x:.{decimals}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    if s in ("-0", ""):
        s = "0"
    return s


def rapid_string(text: str) -> str:
    """A RAPID string literal: printable ASCII, quotes/backslashes doubled, at most 80 characters."""
    clean = "".join(c if 32 <= ord(c) < 127 else "?" for c in text)
    clean = clean.replace("\\", "\\\\").replace('"', '""')
    if len(clean) > MAX_STRING:
        clean = clean[:MAX_STRING - 3] + "..."
        while clean.endswith('\\') or (clean.count('"') % 2):  # never cut an escape in half
            clean = clean[:-4] + "..."
    return f'"{clean}"'


def comment(text: str) -> str:
    return "! " + "".join(c if 32 <= ord(c) < 127 else "?" for c in text).rstrip()


def check_identifier(name: str) -> str:
    if not _IDENT.match(name):
        raise ExportError(f"not a RAPID identifier (letter first, letters/digits/_, <= {MAX_IDENT}): {name!r}")
    return name


def quaternion_from_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion [q1 (w), q2, q3, q4] of a rotation matrix, ABB order, q1 >= 0."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        S = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * S, (R[2, 1] - R[1, 2]) / S, (R[0, 2] - R[2, 0]) / S, (R[1, 0] - R[0, 1]) / S
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        S = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        w, x, y, z = (R[2, 1] - R[1, 2]) / S, 0.25 * S, (R[0, 1] + R[1, 0]) / S, (R[0, 2] + R[2, 0]) / S
    elif R[1, 1] > R[2, 2]:
        S = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        w, x, y, z = (R[0, 2] - R[2, 0]) / S, (R[0, 1] + R[1, 0]) / S, 0.25 * S, (R[1, 2] + R[2, 1]) / S
    else:
        S = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        w, x, y, z = (R[1, 0] - R[0, 1]) / S, (R[0, 2] + R[2, 0]) / S, (R[1, 2] + R[2, 1]) / S, 0.25 * S
    q = np.array([w, x, y, z])
    q /= np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    return tuple(float(c) for c in q)


def _pose(T: np.ndarray) -> str:
    p = [fmt_num(c * 1000.0, 3) for c in T[:3, 3]]
    q = [fmt_num(c, 6) for c in quaternion_from_matrix(T[:3, :3])]
    return f"[[{','.join(p)}],[{','.join(q)}]]"


def tooldata(cell: RobotCell) -> str:
    """``tooldata`` of the cell's tool: TCP (mm, quaternion) in tool0, mass (kg) and centre of gravity (mm)."""
    tool = cell.tool
    mass = max(float(tool.mass), 0.001)  # the controller refuses a zero load mass
    cog = ",".join(fmt_num(c * 1000.0, 3) for c in tool.cog)
    return (f"PERS tooldata {TOOL_NAME}:=[TRUE,{_pose(tool.tcp_frame.matrix())},"
            f"[{fmt_num(mass, 3)},[{cog}],[1,0,0,0],0,0,0]];")


def wobjdata() -> str:
    """World-frame work object: the plan's joint targets do not depend on it; kept for the program's TCP moves."""
    return f"PERS wobjdata {WOBJ_NAME}:=[FALSE,TRUE,\"\",[[0,0,0],[1,0,0,0]],[[0,0,0],[1,0,0,0]]];"


# ----------------------------------------------------------------------------------- joint layout

@dataclass(frozen=True)
class AxisMap:
    """Where each trajectory joint goes in a ``jointtarget``: 6 robot axes (deg) and the track (mm)."""

    robot: tuple[int, ...]
    track: Optional[int]

    @classmethod
    def from_names(cls, joint_names: Sequence[str], track_joint: Optional[str]) -> "AxisMap":
        names = list(joint_names)
        track = names.index(track_joint) if track_joint and track_joint in names else None
        if track_joint and track is None:
            raise ExportError(f"the cell has track joint {track_joint!r} but the trajectory's joints are {names}")
        robot = tuple(i for i in range(len(names)) if i != track)
        if len(robot) != 6:
            raise ExportError(f"RAPID export needs 6 robot axes (+ track), got joints {names}")
        return cls(robot, track)

    def jointtarget(self, q: Sequence[float]) -> str:
        rob = ",".join(fmt_num(math.degrees(q[i])) for i in self.robot)
        ext = [UNUSED_AXIS] * 6
        if self.track is not None:
            ext[0] = fmt_num(q[self.track] * 1000.0)
        return f"[[{rob}],[{','.join(ext)}]]"


def _durations(times: Sequence[float]) -> list[str]:
    """Segment durations as decimal strings whose running sums equal the rounded absolute times."""
    scale = 10 ** TIME_DECIMALS
    ticks = [int(round(t * scale)) for t in times]
    out = []
    for a, b in zip(ticks[:-1], ticks[1:]):
        d = max(b - a, 1)
        out.append(f"{d // scale}.{d % scale:0{TIME_DECIMALS}d}")
    return out


# -------------------------------------------------------------------------------------- modules

@dataclass
class _Writer:
    lines: list[str] = field(default_factory=list)
    level: int = 0

    def add(self, text: str = "") -> None:
        self.lines.append(("  " * self.level + text) if text else "")

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"


def step_number(step: Step) -> int:
    """The 1-based step number people read (``Step.index`` + 1)."""
    return step.index + 1


def module_name(steps: Sequence[Step]) -> str:
    """``S0003_E0012`` for one element built in step 3 (1-based), ``S0003_S0007`` for a block of steps 3..7."""
    if len(steps) == 1:
        return check_identifier(f"S{step_number(steps[0]):04d}_E{steps[0].element:04d}")
    return check_identifier(f"S{step_number(steps[0]):04d}_S{step_number(steps[-1]):04d}")


def proc_name(module: str) -> str:
    return check_identifier(f"P_{module}")


def _tool_signal(cell: RobotCell, options: RapidOptions) -> str:
    """The digital output switching the tool: ``options.signal``, the cell's ``tool.signal_on``, else the
    default of a built-in tool kind (``DEFAULT_SIGNALS``); ExportError for another kind without one."""
    name = options.signal or cell.tool.signal_on or DEFAULT_SIGNALS.get(cell.tool.kind)
    if not name:
        raise ExportError(f"tool kind {cell.tool.kind!r} has no default RAPID signal: set the cell's tool.signal_on "
                          "(or give --signal)", where="$.data.tool.signal_on")
    return check_identifier(name)


def element_module(steps: Sequence[Step], cell: RobotCell, axes: AxisMap, options: RapidOptions,
                   tool_state: bool) -> tuple[str, bool]:
    """The text of one element module and the tool state (on/off) it leaves behind.

    Read from the declared templates and phases (:mod:`barcli.export.phases`): the dwell is waited where
    the tool switches off in a template that holds the element (the gripper lets go of a glued bar),
    linear phases are blended with ``options.linear_zone``, free ones with ``options.free_zone``.
    """
    name = module_name(steps)
    signal = _tool_signal(cell, options)
    w = _Writer()
    w.add(f"MODULE {name}")
    w.level += 1
    w.add(comment(f"barcli: steps {step_number(steps[0])}..{step_number(steps[-1])}, elements "
                  + ", ".join(str(s.element) for s in steps)))
    decl: list[str] = []
    body = _Writer(level=2)
    current: Optional[list[float]] = None
    for step in steps:
        body.add(comment(f"step {step_number(step)}: element {step.element}"))
        for ai, act in enumerate(step.actions):
            where = f"$.data.steps[{step.index}].actions[{ai}]"
            body.add(comment(f"action {ai}: {act.template} (step {step_number(step)}, element {step.element})"))
            if act.tool_on is not None and bool(act.tool_on) != tool_state:
                if tool_state and not act.tool_on and options.dwell > 0 and action_template(act, where).holding:
                    body.add(f"WaitTime {fmt_num(options.dwell, 3)};")
                body.add(f"SetDO {signal}, {1 if act.tool_on else 0};")
                tool_state = bool(act.tool_on)
            traj = act.trajectory
            if traj is None or not traj.points:
                continue
            zone = options.linear_zone if action_phase(act, where).path == "linear" else options.free_zone
            pts = traj.points
            times = [p.time_from_start.seconds for p in pts]
            if any(b <= a for a, b in zip(times[:-1], times[1:])):
                raise ExportError(f"step {step_number(step)} action {ai}: trajectory is not timed (time_from_start must "
                                  "strictly increase); run the time parameterisation first")
            width = max(3, len(str(len(pts) - 1)))
            targets = []
            for pi, p in enumerate(pts):
                if len(p.joint_values) != len(traj.joint_names):
                    raise ExportError(f"step {step_number(step)} action {ai} point {pi}: {len(p.joint_values)} joint values "
                                      f"for {len(traj.joint_names)} joints")
                tname = check_identifier(f"j{step_number(step):04d}_{ai:02d}_{pi:0{width}d}")
                decl.append(f"CONST jointtarget {tname}:={axes.jointtarget(p.joint_values)};")
                targets.append(tname)
            q0 = [float(x) for x in pts[0].joint_values]
            if current is None or max(abs(a - b) for a, b in zip(current, q0)) > 1e-9:
                body.add(f"MoveAbsJ {targets[0]}\\NoEOffs, {options.reposition_speed}, fine, "
                         f"{TOOL_NAME}\\WObj:={WOBJ_NAME};")
            for pi, dt in enumerate(_durations(times), start=1):
                z = "fine" if pi == len(pts) - 1 else zone
                body.add(f"MoveAbsJ {targets[pi]}\\NoEOffs, v1000\\T:={dt}, {z}, {TOOL_NAME}\\WObj:={WOBJ_NAME};")
            current = [float(x) for x in pts[-1].joint_values]
    for d in decl:
        w.add(d)
    w.add(f"PROC {proc_name(name)}()")
    w.lines.extend(body.lines)
    w.add("ENDPROC")
    w.level -= 1
    w.add("ENDMODULE")
    return w.text(), tool_state


def main_module(modules: Sequence[tuple[str, Sequence[Step]]], plan: Plan, cell: RobotCell,
                options: RapidOptions) -> str:
    """The main module: tool and work object, and the element modules in build order."""
    w = _Writer()
    w.add(f"MODULE {MAIN_MODULE}")
    w.level += 1
    total = plan.total_cycle_time
    w.add(comment(f"barcli plan: design {plan.design or '?'}, cell {plan.cell or cell.name or '?'}"))
    w.add(comment(f"{len(plan.steps)} elements in {len(modules)} modules, cycle time "
                  + (f"{total:.1f} s" if total is not None else "not computed")))
    w.add(comment(f"element modules ({options.extension}) must be in {options.program_dir}"))
    w.add(comment("robot axes in degrees, track eax_a in mm; start at the first configuration"))
    if not options.program_dir.endswith("/") and not options.program_dir.endswith(":"):
        raise ExportError(f"program_dir must end in '/' or ':', got {options.program_dir!r}")
    w.add(f"CONST string bcDir:={rapid_string(options.program_dir)};")
    w.add(f"CONST bool bcConfirm:={'TRUE' if options.confirm_each_element else 'FALSE'};")
    w.add(tooldata(cell))
    w.add(wobjdata())
    w.add("VAR num bcKey:=0;")
    w.add("PROC main()")
    w.level += 1
    w.add(f"SetDO {_tool_signal(cell, options)}, 0;")
    for name, steps in modules:
        w.add(comment(f"steps {step_number(steps[0])}..{step_number(steps[-1])}: elements "
                      + ", ".join(str(s.element) for s in steps)))
        w.add(f"RunElement {rapid_string(name)}, {rapid_string(proc_name(name))}, "
              f"{step_number(steps[0])}, {steps[0].element};")
    w.add(f"TPWrite {rapid_string('barcli: build finished')};")
    w.level -= 1
    w.add("ENDPROC")
    w.add("PROC RunElement(string modName, string procName, num stepNo, num elemNo)")
    w.level += 1
    w.add("IF bcConfirm THEN")
    w.level += 1
    w.add('TPReadFK bcKey, "Build step " + NumToStr(stepNo, 0) + ", element " + NumToStr(elemNo, 0) + "?", '
          '"Go", stEmpty, stEmpty, stEmpty, "Stop";')
    w.add("IF bcKey = 5 THEN")
    w.level += 1
    w.add("Stop;")
    w.level -= 1
    w.add("ENDIF")
    w.level -= 1
    w.add("ENDIF")
    w.add('TPWrite "barcli: step " + NumToStr(stepNo, 0) + ", element " + NumToStr(elemNo, 0);')
    w.add(f"Load \\Dynamic, bcDir\\File:=modName + {rapid_string(options.extension)};")
    w.add("%procName%;")
    w.add(f"UnLoad bcDir\\File:=modName + {rapid_string(options.extension)};")
    w.level -= 1
    w.add("ENDPROC")
    w.level -= 1
    w.add("ENDMODULE")
    return w.text()


def rapid_program(plan: Plan, cell: RobotCell, options: RapidOptions = RapidOptions()) -> dict[str, str]:
    """File name -> text of every module of the program (main module first)."""
    if options.controller not in ("irc5", "omnicore"):
        raise ExportError(f"controller must be irc5 or omnicore, got {options.controller!r}")
    if options.elements_per_module < 1:
        raise ExportError("elements_per_module must be at least 1")
    if not plan.steps:
        raise ExportError("the plan has no steps to export")
    names = None
    for step in plan.steps:
        for act in step.actions:
            if act.trajectory is not None and act.trajectory.points:
                names = list(act.trajectory.joint_names)
                break
        if names:
            break
    if names is None:
        raise ExportError("the plan has no trajectories (was it planned with motion=False?)")
    axes = AxisMap.from_names(names, cell.track.joint_name if cell.track else None)
    _tool_signal(cell, options)  # a tool without a signal is refused before any module is written
    k = options.elements_per_module
    blocks = [plan.steps[i:i + k] for i in range(0, len(plan.steps), k)]
    files: dict[str, str] = {}
    modules = []
    tool_state = False
    for block in blocks:
        for step in block:
            for act in step.actions:
                if act.trajectory is not None and act.trajectory.points and list(act.trajectory.joint_names) != names:
                    raise ExportError(f"step {step_number(step)}: trajectories must all use the joints {names}")
        name = module_name(block)
        text, tool_state = element_module(block, cell, axes, options, tool_state)
        files[name + options.extension] = text
        modules.append((name, block))
    main = {MAIN_MODULE + options.extension: main_module(modules, plan, cell, options)}
    return {**main, **files}


def write_rapid(plan: Plan, cell: RobotCell, out_dir: str | os.PathLike,
                options: RapidOptions = RapidOptions()) -> list[Path]:
    """Write the program's modules into ``out_dir`` (each file atomically); returns the paths."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ExportError("output exists and is not a folder", where=str(out))
    files = rapid_program(plan, cell, options)  # build everything before writing anything
    paths = []
    for name, text in files.items():
        try:
            data = text.encode(options.encoding)
        except UnicodeEncodeError as e:
            raise ExportError(f"{name}: character not in {options.encoding}: {e}") from None
        write_atomic(out / name, data)
        paths.append(out / name)
    return paths
