"""Semantic checks of a robot cell: robot id and relative paths, track, tool TCP, obstacle sizes, home (metres)."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any, Iterable, Optional

import numpy as np

from ..model import Finding, RobotCell
from ..model.cell import Box, Cylinder, Mesh
from ..model.names import tool_traits
from .findings import _Findings, _mm
from .limits import _CELL_MM_HINT, MAX_COORD, MAX_LENGTH, MIN_RADIUS

_MODEL_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,127}$")


def _check_rel_path(out: _Findings, value: str, path: str, base_dir: Optional[Path]) -> None:
    """A path in a cell must be relative and stay inside the cell file's folder."""
    what = f"path {value!r}"
    if not value.strip():
        out.error(path, "path is empty; give a file path relative to the cell file.", "path-hostile")
        return
    if "\x00" in value or any(ord(ch) < 32 for ch in value):
        out.error(path, f"{what} contains control characters; give a plain relative file path.", "path-hostile")
        return
    if re.match(r"^[A-Za-z][A-Za-z0-9+.\-]*://", value):
        out.error(path, f"{what} is a URL; barcli reads local files only: copy the file beside the cell file "
                  "and give its relative path.", "path-hostile")
        return
    if value.startswith("~"):
        out.error(path, f"{what} refers to a home folder; give a path relative to the cell file.",
                  "path-hostile")
        return
    win = PureWindowsPath(value)
    if PurePosixPath(value).is_absolute() or win.is_absolute() or win.drive or value.startswith("\\"):
        out.error(path, f"{what} is absolute; give it relative to the cell file's folder (paths may not leave "
                  "that folder), so the cell works on other machines.", "path-hostile")
        return
    depth = 0
    for part in re.split(r"[\\/]+", value):
        if part in ("", "."):
            continue
        depth += -1 if part == ".." else 1
        if depth < 0:
            out.error(path, f"{what} leaves the cell file's folder; keep robot and mesh files in or below that "
                      "folder.", "path-hostile")
            return
    if base_dir is not None:
        target = (base_dir / value.replace("\\", "/"))
        try:
            real = target.resolve()
            inside = real.is_relative_to(base_dir.resolve())
        except (OSError, RuntimeError):
            inside = False
        if not inside:
            out.error(path, f"{what} resolves outside the cell file's folder (through a link); keep the file "
                      "inside it.", "path-hostile")
        elif not real.is_file():
            out.error(path, f"{what}: no such file beside the cell file.", "path-missing")


def _far(point: Iterable[float]) -> float:
    return float(np.max(np.abs(np.asarray(list(point), dtype=float))))


def _check_shape(out: _Findings, shape: Any, path: str, base_dir: Optional[Path], tool: bool) -> None:
    limit = 2.0 if tool else MAX_COORD
    where = "the flange" if tool else "the origin"
    if _far(shape.frame.point) > limit:
        out.error(f"{path}.frame.point", f"shape is {_far(shape.frame.point):.4g} m from {where}, beyond "
                  f"{limit:g} m; {_CELL_MM_HINT}.", "size-absurd")
    dims: list[tuple[str, float]] = []
    if isinstance(shape, Box):
        dims = [(f"size[{k}]", v) for k, v in enumerate(shape.size)]
    elif isinstance(shape, Cylinder):
        dims = [("radius", shape.radius), ("height", shape.height)]
    elif isinstance(shape, Mesh):
        _check_rel_path(out, shape.path, f"{path}.path", base_dir)
        if shape.scale > 1000 or shape.scale < 1e-4:
            out.warn(f"{path}.scale", f"mesh scale {shape.scale:g} is extreme; meshes are in metres (a mesh in "
                     "millimetres needs scale 0.001).", "size-odd")
    for name, v in dims:
        if v > MAX_LENGTH:
            out.error(f"{path}.{name}", f"{name} {v:.4g} m is more than {MAX_LENGTH:g} m; {_CELL_MM_HINT}.",
                      "size-absurd")
        elif v < MIN_RADIUS:
            out.warn(f"{path}.{name}", f"{name} {_mm(v)} is tiny; shapes are in metres.", "size-odd")


def validate_cell(cell: RobotCell, root: str = "$.data", source: Optional[str | os.PathLike] = None
                  ) -> list[Finding]:
    """Semantic findings for a robot cell: robot id and paths, track, tool TCP, obstacle sizes, home.

    ``source``: the cell file, so relative paths can be checked to exist inside its folder.
    """
    out = _Findings()
    base_dir = Path(source).resolve().parent if source is not None else None
    _check_robot(out, cell, root, base_dir)
    _check_track(out, cell, root)
    _check_joints_and_home(out, cell, root)
    _check_tool(out, cell, root, base_dir)
    _check_nozzle_tip(out, cell, root)
    _check_obstacles(out, cell, root, base_dir)
    return out.done()


def _check_robot(out: _Findings, cell: RobotCell, root: str, base_dir: Optional[Path]) -> None:
    """A catalog id or URDF/SRDF paths inside the cell's folder; the base near the origin."""
    rb = cell.robot
    if rb.model is not None and not _MODEL_ID.match(rb.model):
        out.error(f"{root}.robot.model", f"robot model id {rb.model!r} is not a catalog id (letters, digits, "
                  "'_', '-', '.'; e.g. abb_irb4600_40_255); give a URDF path for a robot of your own.",
                  "robot-model-id")
    for name in ("urdf", "srdf"):
        v = getattr(rb, name)
        if v is not None:
            _check_rel_path(out, v, f"{root}.robot.{name}", base_dir)
    if _far(cell.base_frame.point) > MAX_COORD:
        out.error(f"{root}.base_frame.point", f"robot base is {_far(cell.base_frame.point):.4g} m from the origin; "
                  f"{_CELL_MM_HINT}.", "size-absurd")


def _check_track(out: _Findings, cell: RobotCell, root: str) -> None:
    """A unit axis, a stroke and speed a robot track can have, home on the stroke."""
    tr = cell.track
    if tr is None:
        return
    norm = float(np.linalg.norm(tr.axis))
    if norm < 1e-9:
        out.error(f"{root}.track.axis", "track axis is a zero vector; give the direction of travel, e.g. "
                  "[0, -1, 0].", "track-axis")
    elif abs(norm - 1.0) > 1e-3:
        out.warn(f"{root}.track.axis", f"track axis has length {norm:.4g}; it is used as a unit direction "
                 "(normalised).", "track-axis")
    stroke = tr.stroke[1] - tr.stroke[0]
    if stroke > MAX_LENGTH or _far(tr.stroke) > MAX_LENGTH:
        out.error(f"{root}.track.stroke", f"track stroke [{tr.stroke[0]:g}, {tr.stroke[1]:g}] m is longer "
                  f"than any robot track; strokes are in metres (the IRBT 4004 in the paper's cell: 0-3.6 m).",
                  "size-absurd")
    if tr.max_speed > 5.0:
        out.warn(f"{root}.track.max_speed", f"track speed {tr.max_speed:g} m/s is fast for a robot track; "
                 "speeds are in m/s.", "track-speed")
    if tr.joint_name in cell.home:
        h = cell.home[tr.joint_name]
        if not tr.stroke[0] <= h <= tr.stroke[1]:
            out.error(f"{root}.home[{json.dumps(tr.joint_name)}]", f"home track position {h:g} m is outside "
                      f"the stroke [{tr.stroke[0]:g}, {tr.stroke[1]:g}] m.", "home-out-of-range")


def _check_joints_and_home(out: _Findings, cell: RobotCell, root: str) -> None:
    """Joint limits lower < upper, home inside them and in radians."""
    tr = cell.track
    for jn, (lo, hi) in cell.joint_limits.items():
        if lo >= hi:
            out.error(f"{root}.joint_limits[{json.dumps(jn)}]", f"joint limits of {jn} are [{lo:g}, {hi:g}]; give "
                      "[lower, upper] with lower < upper.", "joint-limits")
        elif jn in cell.home and not lo <= cell.home[jn] <= hi:
            out.error(f"{root}.home[{json.dumps(jn)}]", f"home value {cell.home[jn]:g} of {jn} is outside its limits "
                      f"[{lo:g}, {hi:g}].", "home-out-of-range")
    for jn, v in cell.home.items():
        if (tr is None or jn != tr.joint_name) and abs(v) > 7.0:
            out.warn(f"{root}.home[{json.dumps(jn)}]", f"home value {v:g} of {jn} is beyond +-7 rad (400 deg); joint "
                     "values are in radians.", "home-degrees")


def _check_tool(out: _Findings, cell: RobotCell, root: str, base_dir: Optional[Path]) -> None:
    """TCP and centre of gravity in metres near the flange, a mass an arm carries, collision shapes."""
    tool = cell.tool
    tcp = float(np.linalg.norm(tool.tcp_frame.point))
    if tcp > 2.0:
        out.error(f"{root}.tool.tcp_frame.point", f"tool centre point is {tcp:.4g} m from the flange; TCP frames "
                  f"are in metres (the paper's gripper: 0.3705 m); {_CELL_MM_HINT}.", "tool-tcp")
    elif tcp > 1.0:
        out.warn(f"{root}.tool.tcp_frame.point", f"tool centre point is {tcp:.3g} m from the flange, a long "
                 "tool; check it is in metres.", "tool-tcp")
    elif tcp < 1e-6:
        out.warn(f"{root}.tool.tcp_frame.point", "tool centre point is at the flange itself; give the tool's "
                 "TCP offset (e.g. [0, 0, 0.37]).", "tool-tcp")
    if float(np.linalg.norm(tool.cog)) > 2.0:
        out.error(f"{root}.tool.cog", "tool centre of gravity is more than 2 m from the flange; it is in metres.",
                  "tool-cog")
    if tool.mass > 100.0:
        out.warn(f"{root}.tool.mass", f"tool mass {tool.mass:g} kg is beyond what arm robots carry (IRB 4600-40: "
                 "40 kg payload); it is in kg.", "tool-mass")
    for k, sh in enumerate(tool.collision):
        _check_shape(out, sh, f"{root}.tool.collision[{k}]", base_dir, tool=True)


def _check_nozzle_tip(out: _Findings, cell: RobotCell, root: str) -> None:
    """An extruder (a tool kind whose process makes ``nozzle`` contacts) with collision shapes names its
    nozzle tip, the only part the contact rule lets touch."""
    tool = cell.tool
    if tool_traits(tool.kind).nozzle and tool.collision and tool.nozzle_tip is None:
        out.warn(f"{root}.tool.nozzle_tip", "this extruder names no nozzle tip among its collision shapes, so no "
                 "part of it may touch the element it prints or the elements at its node; give the name of the "
                 "tip's shape (the catalog extruders: \"tip\").", "tool-nozzle-tip")


def _check_obstacles(out: _Findings, cell: RobotCell, root: str, base_dir: Optional[Path]) -> None:
    """Obstacle shapes, unique names, pick station and floor in metres."""
    names: dict[str, int] = {}
    for k, sh in enumerate(cell.obstacles):
        _check_shape(out, sh, f"{root}.obstacles[{k}]", base_dir, tool=False)
        if sh.name:
            if sh.name in names:
                out.warn(f"{root}.obstacles[{k}].name", f"obstacle name {sh.name!r} is used twice (also "
                         f"obstacles[{names[sh.name]}]); reports name obstacles, so keep names unique.",
                         "obstacle-name")
            names.setdefault(sh.name, k)
    if cell.pick_station is not None and _far(cell.pick_station.point) > MAX_COORD:
        out.error(f"{root}.pick_station.point", f"pick station is {_far(cell.pick_station.point):.4g} m from the "
                  f"origin; {_CELL_MM_HINT}.", "size-absurd")
    if cell.floor_z is not None and abs(cell.floor_z) > MAX_LENGTH:
        out.error(f"{root}.floor_z", f"floor height {cell.floor_z:g} m is absurd; {_CELL_MM_HINT}.", "size-absurd")
