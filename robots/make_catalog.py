"""Write the robot catalog: robots/<cell>/robot.urdf, robot.srdf, cell.json, extruder.json.

Run from the repository root: ``python robots/make_catalog.py``. Deterministic; the output is
committed, so barcli never runs this at run time.

Kinematics (joint origins, axes) are those of the URDFs compas_fab 2.0 ships in its robot library,
so that its link meshes, referenced here as ``package://compas_fab/...`` and resolved from the
installed package at run time, sit where they belong. Two deliberate differences:

- the IRB 4600 joint-6 origin pitch is exactly pi/2 (compas_fab writes 1.57076, 3.6e-5 rad off,
  which would make the wrist miss being spherical by 5 um);
- joint limits and maximum speeds are ABB's product-specification values (sources beside the
  tables), not compas_fab's.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
D = math.pi / 180.0

# ABB IRB 4600-40/2.55. Working range and axis speeds: ABB "Product specification IRB 4600"
# (3HAC032885-001), "Robot motion" table, IRB 4600-40/2.55 column: axis 1 +-180 deg, 175 deg/s;
# axis 2 -90..+150 deg, 175 deg/s; axis 3 -180..+75 deg, 175 deg/s; axis 4 +-400 deg, 250 deg/s;
# axis 5 -125..+120 deg, 250 deg/s; axis 6 +-400 deg, 360 deg/s (the same values as
# ROS-Industrial's abb_irb4600_support irb4600_40_255 macro). The coop_assembly URDF of the paper
# uses slower 150/150/150/360/360/450 deg/s.
IRB4600_MESH = "package://compas_fab/data/robot_library/abb_irb4600_40_255/abb_irb4600_40_255/meshes/collision/{}.stl"
IRB4600_JOINTS = [
    # name, parent, child, xyz, rpy, axis, lower_deg, upper_deg, speed_deg_s
    ("joint_1", "base_link", "link_1", (0, 0, 0), (0, 0, 0), (0, 0, 1), -180, 180, 175),
    ("joint_2", "link_1", "link_2", (0.175, 0, 0.495), (0, 0, 0), (0, 1, 0), -90, 150, 175),
    ("joint_3", "link_2", "link_3", (0, 0, 1.095), (0, 0, 0), (0, 1, 0), -180, 75, 175),
    ("joint_4", "link_3", "link_4", (0.331, 0, 0.175), (0, 0, 0), (1, 0, 0), -400, 400, 250),
    ("joint_5", "link_4", "link_5", (0.939, 0, 0), (0, 0, 0), (0, 1, 0), -125, 120, 250),
    ("joint_6", "link_5", "link_6", (0.135, 0, 0), (0, math.pi / 2, 0), (0, 0, 1), -400, 400, 360),
]
IRB4600_FIXED = [("joint_6-tool0", "link_6", "tool0", (0, 0, 0), (0, 0, 0)),
                 ("base_link-base", "base_link", "base", (0, 0, 0), (0, 0, 0))]

# ABB IRB 120-3/0.58. ABB "Product specification IRB 120" (3HAC035960-001), "Robot motion":
# axis 1 +-165 deg, 250 deg/s; axis 2 +-110 deg, 250 deg/s; axis 3 -110..+70 deg, 250 deg/s;
# axis 4 +-160 deg, 320 deg/s; axis 5 +-120 deg, 320 deg/s; axis 6 +-400 deg, 420 deg/s.
IRB120_MESH = "package://compas_fab/data/robot_library/abb_irb120_3_58/abb_irb120_support/meshes/irb120_3_58/collision/{}.stl"
IRB120_JOINTS = [
    ("joint_1", "base_link", "link_1", (0, 0, 0), (0, 0, 0), (0, 0, 1), -165, 165, 250),
    ("joint_2", "link_1", "link_2", (0, 0, 0.29), (0, 0, 0), (0, 1, 0), -110, 110, 250),
    ("joint_3", "link_2", "link_3", (0, 0, 0.27), (0, 0, 0), (0, 1, 0), -110, 70, 250),
    ("joint_4", "link_3", "link_4", (0, 0, 0.07), (0, 0, 0), (1, 0, 0), -160, 160, 320),
    ("joint_5", "link_4", "link_5", (0.302, 0, 0), (0, 0, 0), (0, 1, 0), -120, 120, 320),
    ("joint_6", "link_5", "link_6", (0.072, 0, 0), (0, 0, 0), (1, 0, 0), -400, 400, 420),
]
IRB120_FIXED = [("joint_6-flange", "link_6", "flange", (0, 0, 0), (0, 0, 0)),
                ("link_6-tool0", "flange", "tool0", (0, 0, 0), (0, math.pi / 2, 0)),
                ("base_link-base", "base_link", "base", (0, 0, 0), (0, 0, 0))]

# ABB IRBT 4004 track: 0-3.6 m stroke along world -y, as the paper's cell (coop_assembly
# ECL_robot1_with_track.urdf); speed 1.0 m/s as in that URDF (a conservative value).
TRACK = ("track", "track_base", "base_link", (0, 0, 0), (0, 0, 0), (0, -1, 0), 0.0, 3.6, 1.0)

# Link pairs whose collision is never checked: compas_fab's SRDFs (adjacent links, and pairs the
# MoveIt set-up assistant found never collide), plus the track.
IRB4600_DISABLED = [
    ("base_link", "link_1", "Adjacent"), ("base_link", "link_3", "Never"), ("link_1", "link_2", "Adjacent"),
    ("link_1", "link_3", "Never"), ("link_2", "link_3", "Adjacent"), ("link_2", "link_4", "Never"),
    ("link_2", "link_5", "Never"), ("link_2", "link_6", "Never"), ("link_3", "link_4", "Adjacent"),
    ("link_3", "link_5", "Never"), ("link_3", "link_6", "Never"), ("link_4", "link_5", "Adjacent"),
    ("link_4", "link_6", "Default"), ("link_5", "link_6", "Adjacent"),
]
IRB120_DISABLED = [
    ("base_link", "link_1", "Adjacent"), ("base_link", "link_2", "Never"), ("link_1", "link_2", "Adjacent"),
    ("link_2", "link_3", "Adjacent"), ("link_2", "link_5", "Never"), ("link_2", "link_6", "Never"),
    ("link_3", "link_4", "Adjacent"), ("link_3", "link_5", "Never"), ("link_3", "link_6", "Never"),
    ("link_4", "link_5", "Adjacent"), ("link_4", "link_6", "Default"), ("link_5", "link_6", "Adjacent"),
]


def _num(v: float) -> str:
    return repr(float(v)) if v != 0 else "0"


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _link(name: str, mesh: str | None) -> str:
    if mesh is None:
        return f'  <link name="{name}"/>\n'
    return (f'  <link name="{name}">\n    <collision>\n      <geometry>\n'
            f'        <mesh filename="{mesh}"/>\n      </geometry>\n    </collision>\n  </link>\n')


def _joint(name, parent, child, xyz, rpy, axis=None, lower=None, upper=None, velocity=None, kind="revolute") -> str:
    s = f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>\n'
    if axis is not None:
        s += f'    <axis xyz="{_vec(axis)}"/>\n'
        s += f'    <limit lower="{_num(lower)}" upper="{_num(upper)}" effort="0" velocity="{_num(velocity)}"/>\n'
    return s + "  </joint>\n"


def urdf(name: str, comment: str, mesh: str, joints, fixed, track=None) -> str:
    links = ["base_link"] + [j[2] for j in joints]
    s = f'<?xml version="1.0" encoding="utf-8"?>\n<!-- {comment} Generated by robots/make_catalog.py. -->\n'
    s += f'<robot name="{name}">\n'
    if track:
        s += _link(track[1], None)
    for ln in links:
        s += _link(ln, mesh.format(ln))
    for f in fixed:
        s += _link(f[2], None)
    if track:
        tn, tp, tc, txyz, trpy, tax, tlo, thi, tv = track
        s += _joint(tn, tp, tc, txyz, trpy, tax, tlo, thi, tv, kind="prismatic")
    for (jn, par, ch, xyz, rpy, ax, lo, hi, v) in joints:
        s += _joint(jn, par, ch, xyz, rpy, ax, lo * D, hi * D, v * D)
    for (jn, par, ch, xyz, rpy) in fixed:
        s += _joint(jn, par, ch, xyz, rpy, kind="fixed")
    return s + "</robot>\n"


def srdf(name: str, disabled, root: str, track: bool) -> str:
    s = f'<?xml version="1.0" encoding="utf-8"?>\n<!-- Generated by robots/make_catalog.py. -->\n<robot name="{name}">\n'
    s += f'  <group name="manipulator">\n    <chain base_link="{root}" tip_link="tool0"/>\n  </group>\n'
    joints = (["track"] if track else []) + [f"joint_{i}" for i in range(1, 7)]
    s += '  <group_state name="home" group="manipulator">\n'
    s += "".join(f'    <joint name="{j}" value="0"/>\n' for j in joints) + "  </group_state>\n"
    s += '  <end_effector name="flange" parent_link="tool0" group="manipulator"/>\n'
    # "tool" is the link barcli adds for the cell's tool geometry (fixed to tool0). link_5 lies wholly
    # behind the flange plane and tools in front of it, and only joint 6 turns one against the other
    # about the normal of that plane, so they never meet (PyBullet's 1 mm mesh margin would touch).
    pairs = list(disabled) + [("link_5", "tool", "Never")] + ([("track_base", "base_link", "Adjacent")] if track else [])
    s += "".join(f'  <disable_collisions link1="{a}" link2="{b}" reason="{r}"/>\n' for a, b, r in pairs)
    return s + "</robot>\n"


# -- cells --------------------------------------------------------------------------------------
def _box(name, centre, size):
    from barcli.model import Box, Frame

    return Box(name=name, frame=Frame(point=centre), size=size)


def _cyl(name, centre, radius, height):
    from barcli.model import Cylinder, Frame

    return Cylinder(name=name, frame=Frame(point=centre), radius=radius, height=height)


def _tool(kind: str, scale: str):
    """Gripper / extruder of the big (IRB 4600) or desk (IRB 120) cells; geometry in the tool0 frame."""
    from barcli.model import Frame, Tool

    if scale == "big" and kind == "gripper":
        # paper's cell: TCP 0.3705 m along tool0 z (coop_assembly ECL_robot1_with_track.urdf);
        # the bar is held with its axis along the TCP's x axis, fingers on either side (+-y)
        return Tool(kind="gripper", name="bar_gripper", tcp_frame=Frame(point=(0, 0, 0.3705)), mass=6.0,
                    cog=(0, 0, 0.15), signal_on="doGripperClose", collision=[
                        _cyl("adapter", (0, 0, 0.02), 0.075, 0.04),
                        _box("body", (0, 0, 0.14), (0.10, 0.20, 0.20)),
                        _box("finger_left", (0, 0.0195, 0.305), (0.04, 0.012, 0.13)),
                        _box("finger_right", (0, -0.0195, 0.305), (0.04, 0.012, 0.13))])
    if scale == "big":
        # hot-end, a stepped cone: 1 mm tip, 4 mm cone, heater block, body; the last 3 mm before the
        # TCP are left out of the collision geometry so the nozzle may touch the node it extrudes from
        return Tool(kind="extruder", name="hot_end", tcp_frame=Frame(point=(0, 0, 0.245)), mass=4.0,
                    cog=(0, 0, 0.10), signal_on="doExtruderOn", collision=[
                        _cyl("adapter", (0, 0, 0.02), 0.075, 0.04),
                        _cyl("body", (0, 0, 0.1225), 0.03, 0.165),
                        _box("heater", (0, 0, 0.215), (0.03, 0.04, 0.02)),
                        _cyl("cone", (0, 0, 0.2295), 0.004, 0.009),
                        _cyl("tip", (0, 0, 0.23825), 0.001, 0.0055)], nozzle_tip="tip")
    if kind == "gripper":
        return Tool(kind="gripper", name="desk_gripper", tcp_frame=Frame(point=(0, 0, 0.12)), mass=0.6,
                    cog=(0, 0, 0.04), signal_on="doGripperClose", collision=[
                        _box("body", (0, 0, 0.035), (0.04, 0.06, 0.07)),
                        _box("finger_left", (0, 0.0057, 0.095), (0.015, 0.005, 0.05)),
                        _box("finger_right", (0, -0.0057, 0.095), (0.015, 0.005, 0.05))])
    # desk hot-end, the same stepped cone at desk scale (3 mm tip clearance, two element diameters)
    return Tool(kind="extruder", name="desk_hot_end", tcp_frame=Frame(point=(0, 0, 0.09)), mass=0.5,
                cog=(0, 0, 0.03), signal_on="doExtruderOn", collision=[
                    _cyl("body", (0, 0, 0.033), 0.012, 0.066),
                    _box("heater", (0, 0, 0.072), (0.016, 0.02, 0.012)),
                    _cyl("cone", (0, 0, 0.08125), 0.002, 0.0065),
                    _cyl("tip", (0, 0, 0.08575), 0.0008, 0.0025)], nozzle_tip="tip")


# the paper's table (coop_assembly robot_setup.py:98-102, utils.py:43-46): x 0.648-3.087, y -5.02..-0.635,
# top at z 0.004; 0.104 m thick here (its thickness does not matter above the floor)
TABLE = ((0.5 * (0.648 + 3.087), 0.5 * (-5.02 - 0.635), 0.5 * (0.004 - 0.1)), (3.087 - 0.648, 5.02 - 0.635, 0.104))


def cells() -> dict[str, dict[str, object]]:
    from barcli.model import Frame, RobotCell, RobotModel, Track

    accel_note = ("max_accelerations: ABB does not publish them; barcli assumes 4/s x max speed "
                  "(full speed in 0.25 s) unless set here")
    table = _box("table", TABLE[0], TABLE[1])
    out: dict[str, dict[str, object]] = {}
    for kind in ("gripper", "extruder"):
        out.setdefault("abb_irb4600_40_255_track", {})[kind] = RobotCell(
            name=f"abb_irb4600_40_255_track_{kind}",
            robot=RobotModel(model="abb_irb4600_40_255", urdf="robot.urdf", srdf="robot.srdf",
                             base_link="base_link", tool0_link="tool0"),
            track=Track(joint_name="track", axis=(0, -1, 0), stroke=(0.0, 3.6), max_speed=1.0, max_acceleration=2.0),
            tool=_tool(kind, "big"), pick_station=None, obstacles=[table], floor_z=0.0,
            meta={"description": f"the paper's cell: ABB IRB 4600-40/2.55 on an IRBT 4004 track along world -y "
                                 f"(0-3.6 m), {kind}, table obstacle, bar handed over at home",
                  "notes": [accel_note, "track recessed in the floor: the carriage top (robot base) is at z = 0",
                            "assembly cases sit in this cell as bench/cases/cases.json says"]})
        out.setdefault("abb_irb4600_40_255", {})[kind] = RobotCell(
            name=f"abb_irb4600_40_255_{kind}",
            robot=RobotModel(model="abb_irb4600_40_255", urdf="robot.urdf", srdf="robot.srdf",
                             base_link="base_link", tool0_link="tool0"),
            tool=_tool(kind, "big"), pick_station=None, obstacles=[], floor_z=0.0,
            meta={"description": f"ABB IRB 4600-40/2.55, fixed base at the origin, {kind}", "notes": [accel_note]})
        out.setdefault("abb_irb120_3_58", {})[kind] = RobotCell(
            name=f"abb_irb120_3_58_{kind}",
            robot=RobotModel(model="abb_irb120_3_58", urdf="robot.urdf", srdf="robot.srdf",
                             base_link="base_link", tool0_link="tool0"),
            tool=_tool(kind, "desk"), pick_station=None, obstacles=[], floor_z=0.0,
            meta={"description": f"desk cell: ABB IRB 120-3/0.58 on a desk (z = 0), {kind}, for the 0.1-0.3 m "
                                 f"extrusion frames and the small tets cases",
                  "notes": [accel_note,
                            "suggested placement: design base point at (0.35, 0, 0) (barcli import --place-at "
                            "0.35,0,0); the extrusion files' base_frame_in_rob_base (0.6-0.7 m) was for a larger "
                            "robot than the IRB 120's 0.58 m reach"]})
    return out


def main() -> None:
    out = {
        "abb_irb4600_40_255": (urdf("abb_irb4600_40_255", "ABB IRB 4600-40/2.55, fixed base.", IRB4600_MESH,
                                    IRB4600_JOINTS, IRB4600_FIXED),
                               srdf("abb_irb4600_40_255", IRB4600_DISABLED, "base_link", False)),
        "abb_irb4600_40_255_track": (urdf("abb_irb4600_40_255_track",
                                          "ABB IRB 4600-40/2.55 on an IRBT 4004 track along world -y.",
                                          IRB4600_MESH, IRB4600_JOINTS, IRB4600_FIXED, TRACK),
                                     srdf("abb_irb4600_40_255_track", IRB4600_DISABLED, "track_base", True)),
        "abb_irb120_3_58": (urdf("abb_irb120_3_58", "ABB IRB 120-3/0.58, fixed base (desk cell).", IRB120_MESH,
                                 IRB120_JOINTS, IRB120_FIXED),
                            srdf("abb_irb120_3_58", IRB120_DISABLED, "base_link", False)),
    }
    for folder, (u, s) in out.items():
        d = HERE / folder
        d.mkdir(exist_ok=True)
        (d / "robot.urdf").write_text(u)
        (d / "robot.srdf").write_text(s)
        print(f"wrote {d / 'robot.urdf'} and robot.srdf")
    from barcli.model import save_document

    for folder, variants in cells().items():
        for kind, cell in variants.items():
            f = HERE / folder / ("cell.json" if kind == "gripper" else f"{kind}.json")
            save_document(cell, f)
            print(f"wrote {f}")


if __name__ == "__main__":
    main()
