"""The collision world of a cell: robot, tool, held bar, built bars, obstacles, floor (PyBullet DIRECT).

One ``CollisionWorld`` owns one PyBullet client (``with CollisionWorld(cell, network) as world:``).
Every query is one ``performCollisionDetection`` of the whole scene followed by one
``getContactPoints``: pairs that can never matter are switched off once with collision filter
groups and ``setCollisionFilterPair`` (SRDF disabled pairs, geometry-adjacent links, the held bar
against the tool that holds it, the robot base against the floor), and static bodies (built bars,
obstacles, floor) are never tested against each other.

A configuration is in collision when two shapes overlap (Bullet's signed distance < 0). Meshes
(robot links, tool parts, obstacles) collide as their convex hulls, inflated by PyBullet's 1 mm
mesh margin: conservative; give a concave obstacle as several convex mesh parts. One
exception, the "touch by design" rule: a held or probed bar may touch a built bar it is joined to,
at their joint (contact within ``joint zone`` of the joint's points), no deeper than
``penetration_tolerance`` (default 1 mm; tangent designs here meet within 0.16 mm of r_i + r_j). Bars
that share an extrusion node overlap there by construction and may do so anywhere in the node's
zone, to the sum of their radii. Grounded elements (with a support) may rest on the floor, sunk
no deeper than their axis (extrusion frames start on the build plate with their axes at z = 0).

Built bars stand at their design poses, or where the FEA of the partial structure puts them
(``set_built(ids, poses)``, :mod:`barcli.collision.deformed`): a grown cylinder on the displaced
chord, and at its joints the allowed depth grows by the displacement of its contact point.
"""

from __future__ import annotations

import math
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Mapping, Optional, Sequence

import numpy as np

from ..errors import KinematicsError
from ..model import BarNetwork, Box, Cylinder, Mesh, RobotCell, bar_frame
from ..robot import RobotKinematics, cell_srdf_path, parse_srdf_disabled_pairs
from ..robot.urdf import matrix_to_rpy, resolved_urdf_element
from .bullet import pb, pose, quiet

if TYPE_CHECKING:
    from .deformed import BarPose

G_ROBOT, G_STATIC, G_HELD, G_PROBE = 1, 2, 4, 8
M_ROBOT = G_ROBOT | G_STATIC | G_HELD
M_STATIC = G_ROBOT | G_HELD | G_PROBE
M_HELD = G_ROBOT | G_STATIC
M_PROBE = G_STATIC
TOOL_LINK = "tool"
WORLD_LINK = "barcli_world"
PENETRATION_TOLERANCE = 1e-3  # m, joined bars may overlap this much at their joint
DEFAULT_RESOLUTION = 0.01  # m of TCP (and held-bar end) travel between checked configurations
DEFAULT_ANGLE_STEP = math.radians(1.0)  # rad per joint between checked configurations
FAR = 1.0e4
GROW_STEP = 5e-5  # m: a posed built bar's growth is rounded up to a multiple of this (few shapes per bar)


# bar frame (x along the axis) -> PyBullet cylinder frame (z along the axis)
_BAR_TO_CYL = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _xml_origin(parent: ET.Element, T: np.ndarray) -> None:
    r, p, y = matrix_to_rpy(T[:3, :3])
    ET.SubElement(parent, "origin", xyz=" ".join(repr(float(v)) for v in T[:3, 3]), rpy=f"{r!r} {p!r} {y!r}")


def _shape_xml(col: ET.Element, shape) -> None:
    _xml_origin(col, shape.frame.matrix())
    g = ET.SubElement(col, "geometry")
    if isinstance(shape, Box):
        ET.SubElement(g, "box", size=" ".join(repr(float(v)) for v in shape.size))
    elif isinstance(shape, Cylinder):
        ET.SubElement(g, "cylinder", radius=repr(float(shape.radius)), length=repr(float(shape.height)))
    else:
        s = repr(float(shape.scale))
        ET.SubElement(g, "mesh", filename=str(Path(shape.path).resolve()), scale=f"{s} {s} {s}")


class CollisionWorld:
    """Collision queries for one cell (and optionally one bar network); a context manager.

    Configurations are ``RobotKinematics`` vectors (``[track, j1..j6]`` or ``[j1..j6]``).
    """

    def __init__(self, cell: RobotCell, network: Optional[BarNetwork] = None,
                 kinematics: Optional[RobotKinematics] = None,
                 penetration_tolerance: float = PENETRATION_TOLERANCE) -> None:
        self.cell = cell
        self.network = network
        self.kin = kinematics or RobotKinematics.from_cell(cell)
        self.penetration_tolerance = float(penetration_tolerance)
        self._cid: Optional[int] = None
        self._names: dict[tuple[int, int], str] = {}
        self._built: set[int] = set()
        self._held: Optional[int] = None
        self._held_off: Optional[tuple] = None
        self._held_T: Optional[np.ndarray] = None
        self._moving: dict[int, int] = {}  # element -> dynamic body (held or probed)
        self._moving_bodies: set[int] = set()
        self._static: dict[int, int] = {}  # element -> static body (built, at its design pose)
        self._posed: dict[tuple[int, int], int] = {}  # (element, growth in GROW_STEPs) -> static body
        self._active: dict[int, tuple[int, ...]] = {}  # built element -> the bodies standing for it now
        self._slack: dict[int, Mapping[int, float]] = {}  # posed body -> joint index -> extra depth (m)
        self._geom_link_cache: Optional[list[int]] = None
        self._pose_of: dict[int, Optional["BarPose"]] = {}  # built element -> the pose it stands at (None: design)
        self._open()

    # -- set-up ---------------------------------------------------------------------------------
    def _open(self) -> None:
        with quiet():
            self._cid = pb.connect(pb.DIRECT)
        c = self._cid
        # short contact breaking threshold: no stale manifold points survive a jump of the robot
        pb.setPhysicsEngineParameter(contactBreakingThreshold=1e-4, physicsClientId=c)
        self._load_robot()
        self._load_obstacles()
        if self.network is not None:
            self._load_bars()

    def _robot_xml(self) -> str:
        root = resolved_urdf_element(self.kin.urdf.path)
        tool0 = self.cell.robot.tool0_link or "tool0"
        if self.kin.urdf.links[self.kin.urdf.root].collisions:
            # PyBullet's fixed base is static and would never be tested against the (static) bars and
            # obstacles: hang the URDF's root under an empty root link instead
            ET.SubElement(root, "link", name=WORLD_LINK)
            j = ET.SubElement(root, "joint", name=f"{WORLD_LINK}-{self.kin.urdf.root}", type="fixed")
            ET.SubElement(j, "parent", link=WORLD_LINK)
            ET.SubElement(j, "child", link=self.kin.urdf.root)
        if self.cell.tool.collision:
            link = ET.SubElement(root, "link", name=TOOL_LINK)
            for shape in self.cell.tool.collision:
                _shape_xml(ET.SubElement(link, "collision"), shape)
            j = ET.SubElement(root, "joint", name=f"{tool0}-{TOOL_LINK}", type="fixed")
            ET.SubElement(j, "parent", link=tool0)
            ET.SubElement(j, "child", link=TOOL_LINK)
        for link in root.findall("link"):  # unit inertia: keeps PyBullet quiet, links dynamic
            if link.find("inertial") is None:
                inert = ET.SubElement(link, "inertial")
                ET.SubElement(inert, "mass", value="1.0")
                ET.SubElement(inert, "inertia", ixx="0.01", ixy="0", ixz="0", iyy="0.01", iyz="0", izz="0.01")
        return ET.tostring(root, encoding="unicode")

    def _load_robot(self) -> None:
        c = self._cid
        kin = self.kin
        with tempfile.TemporaryDirectory(prefix="barcli_") as d:
            f = Path(d) / "robot.urdf"
            f.write_text(self._robot_xml())
            flags = pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
            with quiet():
                self.robot = pb.loadURDF(str(f), useFixedBase=True, flags=flags, physicsClientId=c)
        n = pb.getNumJoints(self.robot, physicsClientId=c)
        info = [pb.getJointInfo(self.robot, i, physicsClientId=c) for i in range(n)]
        self._link_index = {i[12].decode(): i[0] for i in info}
        self._root_link = WORLD_LINK if self.kin.urdf.links[self.kin.urdf.root].collisions else self.kin.urdf.root
        self._link_index[self._root_link] = -1
        jidx = {i[1].decode(): i[0] for i in info}
        self._synth_track = kin.has_track and kin.joint_names[0] not in jidx
        names = kin.joint_names[1:] if self._synth_track else kin.joint_names
        self._joint_idx = [jidx[nm] for nm in names]
        self._root_T = kin.base_at_zero @ np.linalg.inv(self._root_to_base0())
        pos, orn = pose(self._root_T)
        pb.resetBasePositionAndOrientation(self.robot, pos, orn, physicsClientId=c)
        for name, k in self._link_index.items():
            self._names[(self.robot, k)] = name
        # which links carry geometry; geometry-adjacent pairs (skipping empty links) never collide
        has_geom = {name for name, link in self.kin.urdf.links.items() if link.collisions}
        if self.cell.tool.collision:
            has_geom.add(TOOL_LINK)
        parent = {j.child: j.parent for j in self.kin.urdf.joints.values()}
        if self.cell.tool.collision:
            parent[TOOL_LINK] = self.cell.robot.tool0_link or "tool0"
        disabled: set[tuple[str, str]] = set()
        for link in has_geom:
            p = parent.get(link)
            while p is not None and p not in has_geom:
                p = parent.get(p)
            if p is not None:
                disabled.add(tuple(sorted((link, p))))
        srdf = cell_srdf_path(self.cell)
        if srdf is not None:
            for a, b in parse_srdf_disabled_pairs(srdf):
                if a in self._link_index and b in self._link_index:
                    disabled.add(tuple(sorted((a, b))))
        self.disabled_pairs = sorted(disabled)
        for a, b in self.disabled_pairs:
            pb.setCollisionFilterPair(self.robot, self.robot, self._link_index[a], self._link_index[b], 0,
                                      physicsClientId=c)
        for k in self._link_index.values():
            pb.setCollisionFilterGroupMask(self.robot, k, G_ROBOT, M_ROBOT, physicsClientId=c)
        # links that do not move with the arm joints (root, track carriage, base) never meet the floor
        arm_first = self.kin.arm_chain.names[0]
        self._fixed_links = [self.kin.urdf.root] + ([WORLD_LINK] if self._root_link == WORLD_LINK else [])
        link = self.kin.urdf.joints[arm_first].parent
        while link != self.kin.urdf.root:
            self._fixed_links.append(link)
            link = parent[link]
        self._tool_links = [k for name, k in self._link_index.items() if name == TOOL_LINK]
        if not self._tool_links:  # no tool geometry: the held bar is only excluded against the flange link
            self._tool_links = [self._link_index[self.cell.robot.tool0_link or "tool0"]]
        tool0 = self.cell.robot.tool0_link or "tool0"
        self._tool0_idx = self._link_index[tool0]
        self._flange_geom = [self._link_index[n] for n in (self._nearest_geom(tool0, has_geom, parent),) if n]
        self._tcp = self.cell.tool.tcp_frame.matrix()

    def _nearest_geom(self, link: str, has_geom: set, parent: dict) -> Optional[str]:
        p: Optional[str] = link
        while p is not None and p not in has_geom:
            p = parent.get(p)
        return p

    def _root_to_base0(self) -> np.ndarray:
        base = self.cell.robot.base_link or "base_link"
        T = np.eye(4)
        for j in self.kin.urdf.chain(base):
            T = T @ j.origin
        return T

    def _static_body(self, shape, name: str) -> int:
        c = self._cid
        T = shape.frame.matrix()
        if isinstance(shape, Box):
            sid = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.5 * v for v in shape.size], physicsClientId=c)
        elif isinstance(shape, Cylinder):
            sid = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=shape.radius, height=shape.height,
                                          physicsClientId=c)
        else:
            assert isinstance(shape, Mesh)
            with quiet():
                sid = pb.createCollisionShape(pb.GEOM_MESH, fileName=str(Path(shape.path).resolve()),
                                              meshScale=[shape.scale] * 3, physicsClientId=c)
            if sid < 0:
                raise KinematicsError(f"cannot load obstacle mesh {shape.path}", where=name)
        pos, orn = pose(T)
        b = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=sid, basePosition=pos, baseOrientation=orn,
                               physicsClientId=c)
        pb.setCollisionFilterGroupMask(b, -1, G_STATIC, M_STATIC, physicsClientId=c)
        self._names[(b, -1)] = name
        return b

    def _load_obstacles(self) -> None:
        c = self._cid
        for k, shape in enumerate(self.cell.obstacles):
            self._static_body(shape, shape.name or f"obstacle {k}")
        self.floor: Optional[int] = None
        if self.cell.floor_z is not None:
            sid = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
            self.floor = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=sid,
                                            basePosition=[0, 0, float(self.cell.floor_z)], physicsClientId=c)
            pb.setCollisionFilterGroupMask(self.floor, -1, G_STATIC, M_STATIC, physicsClientId=c)
            self._names[(self.floor, -1)] = "floor"
            for name in self._fixed_links:
                pb.setCollisionFilterPair(self.floor, self.robot, -1, self._link_index[name], 0, physicsClientId=c)

    def _load_bars(self) -> None:
        net = self.network
        assert net is not None
        c = self._cid
        self._bar_T: dict[int, np.ndarray] = {}
        self._bar_shape: dict[int, int] = {}
        self._neigh = net.neighbours()
        self._joints: dict[tuple[int, int], list] = {}
        self._joint_index: dict[int, int] = {}  # id(joint) -> its index in network.joints
        for k, j in enumerate(net.joints):
            self._joints.setdefault(tuple(sorted(j.bars)), []).append(j)
            self._joint_index[id(j)] = k
        for bar in net.bars:
            T = bar_frame(bar.axis.start, bar.axis.end)
            self._bar_T[bar.id] = T
            sid = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=bar.radius, height=bar.axis.length,
                                          physicsClientId=c)
            self._bar_shape[bar.id] = sid
            pos, orn = pose(T @ _BAR_TO_CYL)
            b = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=sid, basePosition=pos, baseOrientation=orn,
                                   physicsClientId=c)
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)  # not built yet
            self._static[bar.id] = b
            self._names[(b, -1)] = f"element {bar.id}"
        self._body_element = {b: e for e, b in self._static.items()}
        self._grounded = net.grounded_bar_ids()

    def _moving_body(self, element: int) -> int:
        """The dynamic body of an element (held or probed), made on first use, parked far away."""
        b = self._moving.get(element)
        if b is None:
            self._require(element)
            b = pb.createMultiBody(baseMass=1.0, baseCollisionShapeIndex=self._bar_shape[element],
                                   basePosition=[FAR, FAR, FAR], physicsClientId=self._cid)
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=self._cid)
            for k in self._tool_links + self._flange_geom:
                pb.setCollisionFilterPair(b, self.robot, -1, k, 0, physicsClientId=self._cid)
            self._moving[element] = b
            self._moving_bodies.add(b)
            self._body_element[b] = element
        return b

    def _require(self, element: int) -> None:
        if self.network is None:
            raise KinematicsError("this CollisionWorld has no bar network; pass network= to use elements")
        if element not in self._static:
            raise KinematicsError(f"element {element} is not in the network")

    # -- context manager --------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if self._cid is not None:
            try:
                pb.disconnect(physicsClientId=self._cid)
            finally:
                self._cid = None

    def __enter__(self) -> "CollisionWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # a forgotten world does not leak its client
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass

    # -- scene state ---------------------------------------------------------------------------
    def set_built(self, element_ids: Iterable[int], poses: Optional[Mapping[int, "BarPose"]] = None,
                  design_too: bool = False) -> None:
        """The partial structure: these elements are built (cylinders of their radius), the others not.

        ``poses`` (element -> :class:`barcli.collision.deformed.BarPose`): stand those built elements on
        their displaced chords, grown by their ``grow`` (rounded up to ``GROW_STEP``), with the extra
        depth ``joint_slack`` allowed at their joints; the others stand at their design poses.
        ``design_too``: a posed element stands at its design pose as well (a contact with either
        counts). Bodies are made once per element and growth and only moved afterwards.
        """
        new = set(int(e) for e in element_ids)
        for e in new - self._built:
            self._require(e)
        c = self._cid
        poses = poses or {}
        for e in self._built - new:
            for b in self._active.pop(e):
                pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)
            self._pose_of.pop(e, None)
        for e in new:
            p = poses.get(e)
            if p is not None and self._pose_of.get(e) is p and (len(self._active.get(e, ())) == 2) == design_too:
                continue                          # the very pose it stands at already
            self._pose_of[e] = p
            if p is None:
                bodies: tuple[int, ...] = (self._static[e],)
            else:
                b = self._posed_body(e, p)
                self._slack[b] = p.joint_slack
                bodies = (b, self._static[e]) if design_too else (b,)
            old = self._active.get(e, ())
            if old != bodies:
                for b in old:
                    if b not in bodies:
                        pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)
                for b in bodies:
                    if b not in old:
                        pb.setCollisionFilterGroupMask(b, -1, G_STATIC, M_STATIC, physicsClientId=c)
                self._active[e] = bodies
        self._built = new

    def _posed_body(self, element: int, p: "BarPose") -> int:
        """The body of ``element`` grown by ``p.grow`` (made on first use), moved onto ``p``'s chord."""
        c = self._cid
        k = max(0, int(math.ceil(float(p.grow) / GROW_STEP - 1e-9)))
        b = self._posed.get((element, k))
        if b is None:
            bar = self.network.bar(element)
            g = k * GROW_STEP
            sid = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=bar.radius + g, height=bar.axis.length + 2 * g,
                                          physicsClientId=c)
            b = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=sid, basePosition=[FAR, FAR, FAR],
                                   physicsClientId=c)
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)
            self._posed[(element, k)] = b
            self._body_element[b] = element
            self._names[(b, -1)] = f"element {element}"
        at = p.memo.get("pose")
        if at is None:
            at = p.memo["pose"] = pose(bar_frame(p.start, p.end) @ _BAR_TO_CYL)   # design length centred on the chord
        pb.resetBasePositionAndOrientation(b, at[0], at[1], physicsClientId=c)
        return b

    @property
    def built(self) -> frozenset[int]:
        return frozenset(self._built)

    def attach(self, element_id: int, grasp_T: np.ndarray) -> None:
        """Hold an element rigidly at the TCP; ``grasp_T`` is the bar frame in the TCP frame (4x4)."""
        self.detach()
        b = self._moving_body(int(element_id))
        self._held = int(element_id)
        self._held_T = np.asarray(grasp_T, dtype=float)
        self._held_off = pose(self._tcp @ self._held_T @ _BAR_TO_CYL)  # held body in the tool0 frame
        pb.setCollisionFilterGroupMask(b, -1, G_HELD, M_HELD, physicsClientId=self._cid)

    def detach(self) -> None:
        """Release the held element (if any)."""
        if self._held is not None:
            b = self._moving[self._held]
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=self._cid)
            pb.resetBasePositionAndOrientation(b, [FAR, FAR, FAR], [0, 0, 0, 1], physicsClientId=self._cid)
        self._held = None
        self._held_T = None
        self._held_off = None

    @property
    def held(self) -> Optional[int]:
        return self._held

    # -- queries -------------------------------------------------------------------------------
    def _set_q(self, q: Sequence[float]) -> None:
        c = self._cid
        q = [float(v) for v in q]
        if len(q) != self.kin.dof:
            raise KinematicsError(f"configuration has {len(q)} values, the cell has {self.kin.dof} joints")
        if self._synth_track:
            T = self._root_T.copy()
            T[:3, 3] += self.kin._track_dir * q[0]
            pos, orn = pose(T)
            pb.resetBasePositionAndOrientation(self.robot, pos, orn, physicsClientId=c)
            q = q[1:]
        pb.resetJointStatesMultiDof(self.robot, self._joint_idx, [[v] for v in q], physicsClientId=c)
        if self._held is not None:
            st = pb.getLinkState(self.robot, self._tool0_idx, computeForwardKinematics=True, physicsClientId=c)
            pos, orn = pb.multiplyTransforms(st[4], st[5], self._held_off[0], self._held_off[1])
            pb.resetBasePositionAndOrientation(self._moving[self._held], pos, orn, physicsClientId=c)

    def _allowed(self, moving_el: int, built_el: int, pa, pb_, depth: float, built_body: Optional[int] = None) -> bool:
        """The touch-by-design rule for a contact between a moving element and a built one (see module
        doc); ``built_body``: the built element's body, whose ``joint_slack`` applies when it is posed."""
        if built_el not in self._neigh.get(moving_el, ()):
            return False
        ra = self.network.bar(moving_el).radius
        rb = self.network.bar(built_el).radius
        pa = np.asarray(pa)
        pb_ = np.asarray(pb_)
        for j in self._joints.get(tuple(sorted((moving_el, built_el))), ()):
            pts = [np.asarray(p) for p in j.points]
            if j.node is not None:  # bars sharing an extrusion node overlap there by construction
                da = self._bar_T[moving_el][:3, 0]
                db = self._bar_T[built_el][:3, 0]
                s = float(np.linalg.norm(np.cross(da, db)))
                zone = (ra + rb) / max(s, 0.1) + (ra + rb)
                max_depth = ra + rb + self.penetration_tolerance
            else:
                zone = 2.0 * (ra + rb) + 2.0 * self.penetration_tolerance
                max_depth = self.penetration_tolerance
            # a sagged built bar: its contact point moved (and its body grew) by this much more
            slack = self._slack.get(built_body) if built_body is not None else None
            if slack:
                extra = slack.get(self._joint_index[id(j)], 0.0)
                max_depth += extra
                zone += extra
            if depth <= max_depth and all(min(float(np.linalg.norm(x - p)) for p in pts) <= zone for x in (pa, pb_)):
                return True
        return False

    def _on_floor(self, element: Optional[int], other_body: int, depth: float) -> bool:
        """A grounded element may rest on the floor, sunk no deeper than its axis (+ tolerance)."""
        return (element is not None and other_body == self.floor and element in self._grounded
                and depth <= self.network.bar(element).radius + self.penetration_tolerance)

    def _contacts(self, ignore: Sequence[int], first_only: bool) -> list[tuple[str, str]]:
        c = self._cid
        pb.performCollisionDetection(physicsClientId=c)
        out: list[tuple[str, str]] = []
        for cp in pb.getContactPoints(physicsClientId=c):
            d = cp[8]
            if d >= 0.0:
                continue
            a, b = cp[1], cp[2]
            ea = self._body_element.get(a) if self.network is not None else None
            eb = self._body_element.get(b) if self.network is not None else None
            if (ea is not None and ea in ignore) or (eb is not None and eb in ignore):
                continue
            if self.floor is not None and (self._on_floor(ea, b, -d) or self._on_floor(eb, a, -d)):
                continue
            if ea is not None and eb is not None:
                if ea == eb:  # a held element meeting its own built copy (it is being placed there)
                    continue
                ma, mb = a in self._moving_bodies, b in self._moving_bodies
                if ma != mb:
                    mov, stat = (ea, eb) if ma else (eb, ea)
                    if self._allowed(mov, stat, cp[5], cp[6], -d, b if ma else a):
                        continue
            out.append((self._name(a, cp[3]), self._name(b, cp[4])))
            if first_only:
                break
        return out

    def _name(self, body: int, link: int) -> str:
        n = self._names.get((body, link))
        if n is None and body in self._moving_bodies:
            e = self._body_element[body]
            n = f"held element {e}" if e == self._held else f"element {e}"
        return n or f"body {body} link {link}"

    def is_free(self, q: Sequence[float], ignore_elements: Sequence[int] = ()) -> bool:
        """Is ``q`` collision-free (robot self-collision, tool, held bar vs built bars, obstacles, floor)?"""
        self._set_q(q)
        return not self._contacts(tuple(ignore_elements), True)

    def collisions(self, q: Sequence[float], ignore_elements: Sequence[int] = ()) -> list[tuple[str, str]]:
        """Colliding pairs at ``q`` by name, e.g. ``("link_4", "element 12")``, sorted, unique."""
        self._set_q(q)
        return sorted(set(tuple(p) for p in self._contacts(tuple(ignore_elements), False)))

    def near_built(self, q: Sequence[float], distance: float, elements: Optional[Iterable[int]] = None) -> set[int]:
        """Built elements (of ``elements``, default all) whose standing bodies come within ``distance`` (m,
        signed distance) of a robot link, the tool or the held bar at ``q``."""
        c = self._cid
        self._set_q(q)
        want = set(self._built) if elements is None else set(int(e) for e in elements) & self._built
        if not want:
            return set()
        body_of = {b: e for e in want for b in self._active.get(e, ())}
        movers = [(self.robot, k) for k in self._geom_links()]
        if self._held is not None:
            movers.append((self._moving[self._held], -1))
        out: set[int] = set()
        for body, link in movers:
            lo, hi = pb.getAABB(body, link, physicsClientId=c)
            over = pb.getOverlappingObjects([v - distance for v in lo], [v + distance for v in hi], physicsClientId=c)
            for ob, _ in over or ():
                e = body_of.get(ob)
                if e is None or e in out:
                    continue
                if pb.getClosestPoints(body, ob, distance, linkIndexA=link, physicsClientId=c):
                    out.add(e)
            if len(out) == len(want):
                break
        return out

    def _geom_links(self) -> list[int]:
        """Robot link indices (-1 = root) that carry collision geometry."""
        if self._geom_link_cache is None:
            c = self._cid
            self._geom_link_cache = [k for k in sorted(set(self._link_index.values()))
                                     if pb.getCollisionShapeData(self.robot, k, physicsClientId=c)]
        return self._geom_link_cache

    def segment_steps(self, q1: Sequence[float], q2: Sequence[float], resolution: float = DEFAULT_RESOLUTION,
                      angle_step: float = DEFAULT_ANGLE_STEP) -> int:
        """Intervals the straight joint-space segment q1 -> q2 is cut into: no joint moves more than
        ``angle_step`` (rad; the track no more than ``resolution`` m) and the TCP and the held bar's ends
        move no more than ``resolution`` (m) per interval."""
        a = np.asarray(q1, dtype=float)
        b = np.asarray(q2, dtype=float)
        dq = np.abs(b - a)
        kinds = self.kin.tcp_chain.kinds
        steps = [dq[k] / (resolution if kinds[k] == "prismatic" else angle_step) for k in range(len(dq))]
        n = max(1, int(math.ceil(max(steps) - 1e-12)))
        for _ in range(3):
            t = np.linspace(0.0, 1.0, n + 1)[:, None]
            pts = self._tracked_points(a + t * (b - a))
            step = float(np.max(np.linalg.norm(np.diff(pts, axis=0), axis=2)))
            if step <= resolution * (1 + 1e-9):
                break
            n = int(math.ceil(n * step / resolution * 1.05))
        return n

    def _tracked_points(self, Q: np.ndarray) -> np.ndarray:
        """(m, k, 3): TCP and, when a bar is held, its two axis ends, for configurations Q."""
        T = self.kin.fk(Q)
        pts = [T[:, :3, 3]]
        if self._held is not None:
            bar = self.network.bar(self._held)
            half = 0.5 * bar.axis.length
            for s in (-half, half):
                p = self._held_T @ np.array([s, 0.0, 0.0, 1.0])
                pts.append((T @ p)[:, :3])
        return np.stack(pts, axis=1)

    def segment_free(self, q1: Sequence[float], q2: Sequence[float], resolution: float = DEFAULT_RESOLUTION,
                     angle_step: float = DEFAULT_ANGLE_STEP, ignore_elements: Sequence[int] = (),
                     include_ends: bool = True) -> bool:
        """Is the straight joint-space segment free? Checked at ``segment_steps`` intervals (<= 1 cm of TCP
        and held-bar travel, <= 1 deg per joint by default), midpoints first."""
        a = np.asarray(q1, dtype=float)
        b = np.asarray(q2, dtype=float)
        n = self.segment_steps(a, b, resolution, angle_step)
        ign = tuple(ignore_elements)
        order = _bisection_order(n)
        if include_ends:
            order = [0, n] + order
        for k in order:
            if not self.is_free(a + (b - a) * (k / n), ign):
                return False
        return True

    def element_free(self, element_id: int, built: Optional[Iterable[int]] = None,
                     ignore_elements: Sequence[int] = ()) -> bool:
        """Is element ``element_id`` at its place in the structure clear of the built bars (``built``, or
        the current partial structure), obstacles and floor? Joined bars may touch at their joint.
        The world's own partial structure (``set_built``) is left unchanged."""
        return not self.element_collisions(element_id, built, ignore_elements, first_only=True)

    def element_collisions(self, element_id: int, built: Optional[Iterable[int]] = None,
                           ignore_elements: Sequence[int] = (), first_only: bool = False) -> list[tuple[str, str]]:
        """What element ``element_id`` at its place hits (names as ``collisions``)."""
        e = int(element_id)
        if self._held == e:
            raise KinematicsError(f"element {e} is held; detach it before probing its final pose")
        want = (set(int(x) for x in built) if built is not None else set(self._built)) - {e}
        for x in want:
            self._require(x)
        extra = want - self._built  # switched on for this probe only; built bars not in ``want`` are skipped
        c = self._cid
        for x in extra:
            pb.setCollisionFilterGroupMask(self._static[x], -1, G_STATIC, M_STATIC, physicsClientId=c)
        twin = e in self._built  # the element's own built body would overlap the probe entirely
        if twin:
            for x in self._active[e]:
                pb.setCollisionFilterGroupMask(x, -1, 0, 0, physicsClientId=c)
        b = self._moving_body(e)
        pos, orn = pose(self._bar_T[e] @ _BAR_TO_CYL)
        pb.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=c)
        pb.setCollisionFilterGroupMask(b, -1, G_PROBE, M_PROBE, physicsClientId=c)
        try:
            pb.performCollisionDetection(physicsClientId=c)
            out = []
            for cp in pb.getContactPoints(bodyA=b, physicsClientId=c):
                if cp[8] >= 0.0:
                    continue
                other = self._body_element.get(cp[2])
                if other is not None and (other in ignore_elements or other not in want):
                    continue
                if other is not None and self._allowed(e, other, cp[5], cp[6], -cp[8], cp[2]):
                    continue
                if self._on_floor(e, cp[2], -cp[8]):
                    continue
                out.append((f"element {e}", self._name(cp[2], cp[4])))
                if first_only:
                    break
        finally:
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)
            pb.resetBasePositionAndOrientation(b, [FAR, FAR, FAR], [0, 0, 0, 1], physicsClientId=c)
            for x in extra:  # the world's partial structure is left as it was
                pb.setCollisionFilterGroupMask(self._static[x], -1, 0, 0, physicsClientId=c)
            if twin:
                for x in self._active[e]:
                    pb.setCollisionFilterGroupMask(x, -1, G_STATIC, M_STATIC, physicsClientId=c)
        return sorted(set(out))


def _bisection_order(n: int) -> list[int]:
    """Interior indices 1..n-1, coarse to fine (midpoint first), as OMPL's discrete motion validator."""
    out: list[int] = []
    seen = {0, n}
    queue = [(0, n)]
    while queue:
        nxt = []
        for lo, hi in queue:
            if hi - lo < 2:
                continue
            mid = (lo + hi) // 2
            if mid not in seen:
                seen.add(mid)
                out.append(mid)
            nxt.append((lo, mid))
            nxt.append((mid, hi))
        queue = nxt
    return out
