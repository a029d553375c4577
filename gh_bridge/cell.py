"""Robot cell export: base plane, track, tool, pick plane, box obstacles -> a ``RobotCell`` document.

The layout is what ``barcli.model.RobotCell`` dumps. Defaults follow the paper's cell as the
reference implementation sets it up (``bench/cases/SOURCES.md`` of the repository): ABB IRB 4600-40/2.55 on a
track along world -y, 0-3.6 m (URDF range), gripper TCP 0.3705 m along tool0's z.
"""

import os
from typing import Any, Dict, Optional, Sequence, Tuple, Union

from . import __version__
from .envelopes import document, frame, write_json, write_text
from .geometry import distance, sub, unit, vec
from .network import ExportInputError

DEFAULT_ROBOT = "abb_irb4600_40_255"
GRIPPER_TCP_Z_M = 0.3705  # coop_assembly ECL_robot1_with_track.urdf, lines 238-239
# No public figure for an extruder: 0.245 m along z is the hot-end of barcli's IRB 4600 catalog
# cell (robots/README.md); give your own tool's TCP.
EXTRUDER_TCP_Z_M = 0.245
TRACK_DEFAULTS = {"joint_name": "track", "axis": [0.0, -1.0, 0.0], "stroke": [0.0, 3.6],
                  "max_speed": 1.0, "max_acceleration": 2.0}

PlaneLike = Union[dict, Sequence[Sequence[float]]]


def _frame(value: Any, s: float, what: str) -> dict:
    """A Frame envelope from (origin, xaxis, yaxis) or a Frame envelope/dict; origin scaled by s."""
    try:
        if isinstance(value, dict):
            data = value.get("data", value) if value.get("dtype", "compas.geometry/Frame") == "compas.geometry/Frame" \
                else None
            if data is None:
                raise ValueError("dtype {!r} is not a Frame".format(value.get("dtype")))
            o, x, y = data["point"], data.get("xaxis", (1, 0, 0)), data.get("yaxis", (0, 1, 0))
        else:
            o, x, y = value
        o = vec(o)
        return frame((o[0] * s, o[1] * s, o[2] * s), x, y)
    except (TypeError, ValueError, KeyError) as e:
        raise ExportInputError("{}: needs a plane (origin, x axis, y axis): {}".format(what, e))


def _track(track: Any, s: float) -> Optional[dict]:
    if track is None or track is False:
        return None
    out = dict(TRACK_DEFAULTS)
    if track is True:
        return out
    if isinstance(track, dict):
        unknown = set(track) - set(TRACK_DEFAULTS)
        if unknown:
            raise ExportInputError("track: unknown keys {}".format(", ".join(sorted(unknown))))
        out.update(track)
        out["axis"] = list(unit(vec(out["axis"])))
        out["stroke"] = [float(out["stroke"][0]) * s, float(out["stroke"][1]) * s]
        out["max_speed"] = float(out["max_speed"]) * s
        out["max_acceleration"] = float(out["max_acceleration"]) * s
    else:  # a line along the track: start = travel 0, end = full stroke
        try:
            a, b = (vec(p) for p in track)
        except (TypeError, ValueError) as e:
            raise ExportInputError("track: give True, a dict or a line (start, end): {}".format(e))
        length = distance(a, b)
        if length <= 0:
            raise ExportInputError("track: the track line has zero length")
        out["axis"] = list(unit(sub(b, a)))
        out["stroke"] = [0.0, length * s]
    if not out["stroke"][0] < out["stroke"][1]:
        raise ExportInputError("track: stroke must be [min, max] with min < max, got {}".format(out["stroke"]))
    return out


def _box(ob: Any, s: float, k: int, what: str) -> dict:
    if isinstance(ob, dict) and ob.get("kind") == "mesh":  # from write_robot_cell: an OBJ beside the cell
        return {"kind": "mesh", "name": str(ob.get("name") or "{}_{}".format(what.rstrip("s"), k)),
                "frame": _frame(ob.get("frame", ((0, 0, 0), (1, 0, 0), (0, 1, 0))), s, "{}[{}].frame".format(what, k)),
                "path": str(ob["path"]), "scale": float(ob.get("scale", 1.0))}
    try:
        if isinstance(ob, dict):
            fr, size, name = ob["frame"], ob["size"], ob.get("name", "")
        elif len(ob) == 3:
            fr, size, name = ob
        else:
            fr, size = ob
            name = ""
        size = [float(v) * s for v in size]
    except (TypeError, ValueError, KeyError) as e:
        raise ExportInputError("{}[{}]: needs (frame, size) or {{frame, size, name}}: {}".format(what, k, e))
    if len(size) != 3 or not all(v > 0 for v in size):
        raise ExportInputError("{}[{}]: size needs 3 positive lengths, got {}".format(what, k, size))
    return {"kind": "box", "name": str(name or "{}_{}".format(what.rstrip("s"), k)),
            "frame": _frame(fr, s, "{}[{}].frame".format(what, k)), "size": size}


def export_robot_cell(base_plane: PlaneLike = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
                      track: Any = None,
                      tool: str = "gripper",
                      robot_model: Optional[str] = DEFAULT_ROBOT,
                      pick_plane: Optional[PlaneLike] = None,
                      obstacles: Sequence[Any] = (),
                      name: str = "",
                      units: str = "m",
                      tcp: Any = None,
                      tool_mass: float = 1.0,
                      tool_cog: Optional[Sequence[float]] = None,
                      tool_collision: Sequence[Any] = (),
                      signal_on: str = "",
                      floor_z: Optional[float] = None,
                      home: Optional[Dict[str, float]] = None,
                      urdf: Optional[str] = None,
                      meta: Optional[dict] = None) -> dict:
    """A ``RobotCell`` document (always metres; inputs in ``units``, "m" or "mm").

    ``track``: None (no track), True (IRBT 4004 defaults), a dict of Track fields, or a line
    whose start is travel 0 and whose end is the full stroke. ``tcp``: an offset along tool0's z
    or a plane in the tool0 frame; ``tool_mass`` kg, ``tool_cog`` in tool0 (default the model's
    0.05 m along z). ``obstacles``/``tool_collision``: boxes as (frame, size)
    with the frame at the box centre and full edge lengths.
    """
    s = {"m": 1.0, "mm": 1e-3}.get(units)
    if s is None:
        raise ExportInputError("units must be 'm' or 'mm', got {!r}".format(units))
    if tool not in ("gripper", "extruder"):
        raise ExportInputError("tool must be 'gripper' or 'extruder', got {!r}".format(tool))
    if not robot_model and not urdf:
        raise ExportInputError("give a catalog robot model (e.g. {}) or a URDF path".format(DEFAULT_ROBOT))
    if tcp is None:
        tcp_frame = frame((0.0, 0.0, GRIPPER_TCP_Z_M if tool == "gripper" else EXTRUDER_TCP_Z_M))
    elif isinstance(tcp, (int, float)):
        tcp_frame = frame((0.0, 0.0, float(tcp) * s))
    else:
        tcp_frame = _frame(tcp, s, "tcp")
    mass = float(tool_mass)
    if not mass >= 0:
        raise ExportInputError("tool_mass must be >= 0 kg, got {}".format(tool_mass))
    cog = [0.0, 0.0, 0.05] if tool_cog is None else [c * s for c in vec(tool_cog)]
    tool_doc = {"kind": tool, "name": tool, "tcp_frame": tcp_frame, "mass": mass, "cog": cog,
                "collision": [_box(b, s, k, "tool_collision") for k, b in enumerate(tool_collision)],
                "signal_on": str(signal_on), "nozzle_tip": None}
    data = {
        "name": str(name),
        "robot": {"model": robot_model or None, "urdf": urdf, "srdf": None, "base_link": None, "tool0_link": None},
        "base_frame": _frame(base_plane, s, "base_plane"),
        "track": _track(track, s),
        "tool": tool_doc,
        "pick_station": None if pick_plane is None else _frame(pick_plane, s, "pick_plane"),
        "obstacles": [_box(b, s, k, "obstacles") for k, b in enumerate(obstacles)],
        "home": {str(k): float(v) for k, v in sorted((home or {}).items())},
        "joint_limits": {},
        "max_speeds": {},
        "max_accelerations": {},
        "floor_z": None if floor_z is None else float(floor_z) * s,
        "meta": dict({"source_format": "gh_bridge", "gh_bridge_version": __version__}, **(meta or {})),
    }
    return document("RobotCell", data)


def obj_text(vertices: Sequence[Sequence[float]], faces: Sequence[Sequence[int]], s: float = 1.0) -> str:
    """Wavefront OBJ of a mesh (vertices scaled by s to metres; faces of 3 or 4 0-based indices)."""
    n = len(vertices)
    lines = ["# barcli obstacle mesh, metres"]
    for v in vertices:
        x, y, z = vec(v)
        lines.append("v {!r} {!r} {!r}".format(x * s, y * s, z * s))
    for k, f in enumerate(faces):
        idx = [int(i) for i in f]
        if len(idx) == 4 and idx[2] == idx[3]:  # Rhino stores triangles as quads with C == D
            idx = idx[:3]
        if len(idx) not in (3, 4) or min(idx) < 0 or max(idx) >= n:
            raise ExportInputError("mesh face {}: needs 3 or 4 vertex indices below {}, got {}".format(k, n, list(f)))
        lines.append("f " + " ".join(str(i + 1) for i in idx))
    return "\n".join(lines) + "\n"


def write_robot_cell(path: str, mesh_obstacles: Sequence[Tuple[str, Sequence[Sequence[float]], Sequence[Sequence[int]]]] = (),
                     obstacles: Sequence[Any] = (), units: str = "m", **kwargs: Any) -> str:
    """Write a RobotCell file, with each mesh obstacle (name, vertices, faces) as an OBJ (metres) in
    ``<cell name>_meshes/`` beside it; the other arguments are those of ``export_robot_cell``."""
    s = {"m": 1.0, "mm": 1e-3}.get(units)
    if s is None:
        raise ExportInputError("units must be 'm' or 'mm', got {!r}".format(units))
    folder = os.path.dirname(os.path.abspath(path))
    sub = os.path.splitext(os.path.basename(path))[0] + "_meshes"
    entries = list(obstacles)
    used = set()
    for k, (name, vertices, faces) in enumerate(mesh_obstacles):
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in str(name or "")) or "mesh_{}".format(k)
        while safe in used:
            safe += "_{}".format(k)
        used.add(safe)
        rel = "{}/{}.obj".format(sub, safe)
        write_text(os.path.join(folder, sub, safe + ".obj"), obj_text(vertices, faces, s))
        entries.append({"kind": "mesh", "name": str(name or safe), "path": rel, "scale": 1.0})
    doc = export_robot_cell(obstacles=entries, units=units, **kwargs)
    return write_json(path, doc)


__all__ = ["DEFAULT_ROBOT", "GRIPPER_TCP_Z_M", "export_robot_cell", "obj_text", "write_robot_cell"]
