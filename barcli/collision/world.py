"""The collision world of a cell: robot, tool, held bar, built bars, obstacles, floor (PyBullet DIRECT).

One ``CollisionWorld`` owns one PyBullet client (``with CollisionWorld(cell, network) as world:``).
Every query is one ``performCollisionDetection`` of the whole scene followed by one
``getContactPoints``: pairs that can never matter are switched off once with collision filter
groups and ``setCollisionFilterPair`` (SRDF disabled pairs, geometry-adjacent links, the held bar
against the tool that holds it, the robot base against the floor), and static bodies (built bars,
obstacles, floor) are never tested against each other.

What may touch what is the contact rule of :mod:`barcli.collision.contact` (``set_contact`` names
the phase's kind): robot, tool and held bar keep ``clearance`` from every built bar, obstacle and
the floor unless the phase allows a contact by design; robot self-collision is overlap (d < 0).
Two ways to measure it:

- the planner's (default): built bars, box and cylinder obstacles are inflated by ``clearance`` plus
  ``PLANNER_MARGIN`` (radius + c, length + 2 c) and the floor raised by it, so Bullet's overlap test (d < 0) means
  "closer than c" at no extra cost per query (conservative: an inflated cylinder contains every
  point within c of the bar); mesh obstacles are asked with ``getClosestPoints(distance=c)``;
- ``exact=True`` (``barcli check``): the true shapes; every static body whose bounding box comes
  within ``MEASURE_RANGE`` of a moving part's is measured with a fresh ``getClosestPoints``
  (:meth:`CollisionWorld.distances`), self-collision from the contact points.

Meshes (robot links, tool parts, obstacles) collide as their convex hulls, inflated by PyBullet's
1 mm mesh margin: conservative; give a concave obstacle as several convex mesh parts. The tool's
declared nozzle tip (``Tool.nozzle_tip``) is a link of its own (``NOZZLE_LINK``), so a contact says
whether the tip or the rest of the tool (``TOOL_LINK``) touched.

Built bars stand at their design poses, or where the FEA of the partial structure puts them
(``set_built(ids, poses)``, :mod:`barcli.collision.deformed`): a grown cylinder on the displaced
chord (inflated like the others), and at its joints the insert rule measures the held bar against
the displaced chord and allows the displacement of the contact point on top of the design overlap.
"""

from __future__ import annotations

import bisect
import math
import tempfile
from dataclasses import dataclass
from functools import lru_cache
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Mapping, Optional, Sequence

import numpy as np

from ..errors import KinematicsError
from ..model import BarNetwork, Box, Cylinder, Mesh, RobotCell, bar_frame, bar_frames
from ..robot import RobotKinematics, cell_srdf_path, parse_srdf_disabled_pairs
from ..robot.urdf import matrix_to_rpy, resolved_urdf_element
from .bullet import pb, pose, quiet
from .contact import CLEAR, Contact, ContactRule, JointContacts, near_unjoined_pairs

if TYPE_CHECKING:
    from .deformed import BarPose

G_ROBOT, G_STATIC, G_HELD, G_PROBE = 1, 2, 4, 8
M_ROBOT = G_ROBOT | G_STATIC | G_HELD
M_STATIC = G_ROBOT | G_HELD | G_PROBE
M_HELD = G_ROBOT | G_STATIC
M_PROBE = G_STATIC
TOOL_LINK = "tool"
NOZZLE_LINK = "tool_nozzle_tip"
WORLD_LINK = "barcli_world"
MEASURE_RANGE = 0.01  # m: exact mode reports every pair closer than this (at least 2 x clearance)
# m: an element being printed stands piece by piece, the pieces printed completely (the one the nozzle is
# printing is left out: it lies within PIECE_LENGTH behind the TCP, where only the nozzle tip reaches).
# Every piece is this long (they overlap a little), so one set of bodies serves every element of a radius
PIECE_LENGTH = 0.002
POOL_SPARE = 4  # piece bodies kept beyond the element's own count
# the planner keeps this much more than the clearance (fraction of it) at its samples, so that between
# them, where barcli check samples, at least the clearance is left (a body passing an edge 1 mm away
# comes 0.6 mm closer between samples 2.5 mm apart, the planner's fine re-check spacing)
PLANNER_MARGIN = 0.25
DEFAULT_RESOLUTION = 0.01  # m of TCP (and held-bar end) travel between checked configurations
DEFAULT_ANGLE_STEP = math.radians(1.0)  # rad per joint between checked configurations
FAR = 1.0e4
STEPS_KEPT = 50_000  # segment_steps results kept (then forgotten all at once)
MOVING_KEPT = 3  # dynamic bodies (held or probed elements) kept made; older ones are removed
POSED_KEPT = 2  # bodies kept per posed element (growths), the one standing included
FEW_SAMPLES = 8  # a segment's first samples set the held bar from PyBullet's flange frame, the rest from batched FK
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


class _DesignBodies(dict):
    """element -> its design-pose body, made when first asked for (``CollisionWorld._design_body``)."""

    def __init__(self, world: "CollisionWorld") -> None:
        super().__init__()
        self._world = world

    def __missing__(self, element: int) -> int:
        self._world._require(element)
        b = self[element] = self._world._design_body(element)
        return b


class CollisionWorld:
    """Collision queries for one cell (and optionally one bar network); a context manager.

    Configurations are ``RobotKinematics`` vectors (``[track, j1..j6]`` or ``[j1..j6]``).
    """

    def __init__(self, cell: RobotCell, network: Optional[BarNetwork] = None,
                 kinematics: Optional[RobotKinematics] = None, rule: Optional[ContactRule] = None,
                 exact: bool = False) -> None:
        self.cell = cell
        self.network = network
        self.kin = kinematics or RobotKinematics.from_cell(cell)
        self.rule = rule or ContactRule()
        self.exact = bool(exact)
        # m added to every static shape: the clearance and a margin for what happens between the samples
        self.inflate = 0.0 if self.exact else float(self.rule.clearance) * (1.0 + PLANNER_MARGIN)
        self.measure_range = max(MEASURE_RANGE, 2.0 * self.rule.clearance)
        self._contact: Contact = CLEAR
        self._jc: Optional[JointContacts] = JointContacts(network, self.rule) if network is not None else None
        self._q_all: Optional[np.ndarray] = None  # the configuration set last
        self._q_tcp: Optional[np.ndarray] = None  # its TCP pose (double precision), when asked for
        self._q_key: Optional[tuple] = None  # (configuration bytes, scene token) set last
        self._q_axis: Optional[tuple] = None  # the held bar's axis ends at it, when asked for
        self._scene_token = 0  # changes whenever the held bar or the contact kind changes
        self._scene_version = 0  # changes whenever anything a query meets may change (built bars too)
        self._free_at: dict[tuple, set[int]] = {}  # segment and scene version -> sample counts found free
        self._pieces: dict[int, list[tuple[int, float, float]]] = {}  # element -> (body, from, to) along its axis
        self._pieces_on: set[int] = set()
        self._piece_pool: dict[tuple, list[int]] = {}  # (bar radius, piece length) -> piece bodies, reused
        self._pieces_shown: tuple = (None, -1)  # the pieces list shown and how many of it stand
        self._printing: dict[tuple, tuple] = {}  # (element, print start) -> its axis start, direction, pieces, ends
        self._mesh_static: list[int] = []
        self._body_element: dict[int, int] = {}
        self._grounded: set[int] = set()
        self._aabb: dict[int, tuple] = {}
        self._boxes_key = None
        self._chord: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # posed body -> its displaced axis ends (m)
        self._geometry_changes = 0  # static bodies moved or removed (PyBullet reuses the ids of removed ones)
        self._cid: Optional[int] = None
        self._names: dict[tuple[int, int], str] = {}
        self._built: set[int] = set()
        self._held: Optional[int] = None
        self._held_off: Optional[tuple] = None
        self._held_T: Optional[np.ndarray] = None
        self._held_half = 0.0  # m: half the held bar's length
        self._steps: dict[tuple, int] = {}  # segment_steps, by segment, spacing and held grasp
        self._held_ends: list[np.ndarray] = []
        self._moving: dict[int, int] = {}  # element -> dynamic body (held or probed)
        self._moving_bodies: set[int] = set()
        # element -> static body (built, at its design pose), made on first use: a body costs every
        # query its bounding-box update even while switched off, and deformed scenes never use these
        self._static: dict[int, int] = _DesignBodies(self)
        self._shapes: dict[tuple[int, int], int] = {}  # (element, growth in GROW_STEPs, -1: design) -> shape
        self._posed: dict[int, dict[int, int]] = {}  # element -> growth in GROW_STEPs -> static body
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
        for name, shapes in self._tool_parts().items():
            link = ET.SubElement(root, "link", name=name)
            for shape in shapes:
                _shape_xml(ET.SubElement(link, "collision"), shape)
            j = ET.SubElement(root, "joint", name=f"{tool0}-{name}", type="fixed")
            ET.SubElement(j, "parent", link=tool0)
            ET.SubElement(j, "child", link=name)
        for link in root.findall("link"):  # unit inertia: keeps PyBullet quiet, links dynamic
            if link.find("inertial") is None:
                inert = ET.SubElement(link, "inertial")
                ET.SubElement(inert, "mass", value="1.0")
                ET.SubElement(inert, "inertia", ixx="0.01", ixy="0", ixz="0", iyy="0.01", iyz="0", izz="0.01")
        return ET.tostring(root, encoding="unicode")

    def _tool_parts(self) -> dict[str, list]:
        """Tool links and their shapes: the nozzle tip (if declared) alone, the rest as one link."""
        tip = self.cell.tool.nozzle_tip
        rest = [sh for sh in self.cell.tool.collision if tip is None or sh.name != tip]
        out: dict[str, list] = {}
        if rest:
            out[TOOL_LINK] = rest
        if tip is not None:
            out[NOZZLE_LINK] = [sh for sh in self.cell.tool.collision if sh.name == tip]
        return out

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
        tool_parts = list(self._tool_parts())
        has_geom.update(tool_parts)
        parent = {j.child: j.parent for j in self.kin.urdf.joints.values()}
        for name in tool_parts:
            parent[name] = self.cell.robot.tool0_link or "tool0"
        disabled: set[tuple[str, str]] = set()
        for link in has_geom:
            p = parent.get(link)
            while p is not None and p not in has_geom:
                p = parent.get(p)
            if p is not None:
                disabled.add(tuple(sorted((link, p))))
        if len(tool_parts) == 2:  # the parts of one rigid tool never collide with each other
            disabled.add(tuple(sorted(tool_parts)))
        srdf = cell_srdf_path(self.cell)
        if srdf is not None:
            for a, b in parse_srdf_disabled_pairs(srdf):
                for a2, b2 in ((a, b), *(((NOZZLE_LINK, b),) if a == TOOL_LINK else ()),
                               *(((a, NOZZLE_LINK),) if b == TOOL_LINK else ())):
                    if a2 in self._link_index and b2 in self._link_index:
                        disabled.add(tuple(sorted((a2, b2))))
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
        self._tool_links = [k for name, k in self._link_index.items() if name in (TOOL_LINK, NOZZLE_LINK)]
        self._nozzle_link = self._link_index.get(NOZZLE_LINK)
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
        """An obstacle: boxes and cylinders inflated by ``inflate``; meshes as they are (see ``_mesh_static``)."""
        c = self._cid
        T = shape.frame.matrix()
        k = self.inflate
        if isinstance(shape, Box):
            sid = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.5 * v + k for v in shape.size], physicsClientId=c)
        elif isinstance(shape, Cylinder):
            sid = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=shape.radius + k, height=shape.height + 2 * k,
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
        if isinstance(shape, Mesh):
            self._mesh_static.append(b)
        return b

    def _load_obstacles(self) -> None:
        c = self._cid
        self._obstacle_bodies = [self._static_body(shape, shape.name or f"obstacle {k}")
                                 for k, shape in enumerate(self.cell.obstacles)]
        self.floor: Optional[int] = None
        if self.cell.floor_z is not None:
            sid = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
            self.floor = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=sid,
                                            basePosition=[0, 0, float(self.cell.floor_z) + self.inflate],
                                            physicsClientId=c)
            pb.setCollisionFilterGroupMask(self.floor, -1, G_STATIC, M_STATIC, physicsClientId=c)
            self._names[(self.floor, -1)] = "floor"
            for name in self._fixed_links:
                pb.setCollisionFilterPair(self.floor, self.robot, -1, self._link_index[name], 0, physicsClientId=c)
        self._floor_exempt = {self._link_index[name] for name in self._fixed_links}

    def _load_bars(self) -> None:
        net = self.network
        assert net is not None
        c = self._cid
        self._bar_T: dict[int, np.ndarray] = {}
        self._bar_shape: dict[int, int] = {}
        self._joint_index: dict[int, int] = {}  # id(joint) -> its index in network.joints
        self._pair_joints: dict[tuple[int, int], list[int]] = {}  # bar pair -> indices of its joints
        for j_k, j in enumerate(net.joints):
            self._joint_index[id(j)] = j_k
            self._pair_joints.setdefault(tuple(sorted(j.bars)), []).append(j_k)
        for bar in net.bars:
            T = bar_frame(bar.axis.start, bar.axis.end)
            self._bar_T[bar.id] = T
            self._bar_shape[bar.id] = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=bar.radius,
                                                              height=bar.axis.length, physicsClientId=c)
        self._grounded = set(net.grounded_bar_ids())

    def _design_body(self, element: int) -> int:
        """The static body of an element at its design pose (inflated like every built bar), switched off."""
        c = self._cid
        sid = self._shape(element, -1) if self.inflate > 0 else self._bar_shape[element]
        pos, orn = pose(self._bar_T[element] @ _BAR_TO_CYL)
        b = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=sid, basePosition=pos, baseOrientation=orn,
                               physicsClientId=c)
        pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)  # not built yet
        self._names[(b, -1)] = f"element {element}"
        self._body_element[b] = element
        return b

    def _shape(self, element: int, k: int) -> int:
        """The cylinder of an element grown by ``k`` GROW_STEPs (-1: none) and inflated, made once: bodies
        come and go with the partial structure, their shapes stay."""
        sid = self._shapes.get((element, k))
        if sid is None:
            bar = self.network.bar(element)
            g = max(k, 0) * GROW_STEP + self.inflate
            sid = self._shapes[(element, k)] = pb.createCollisionShape(
                pb.GEOM_CYLINDER, radius=bar.radius + g, height=bar.axis.length + 2 * g, physicsClientId=self._cid)
        return sid

    def _unbuild(self, element: int) -> None:
        """Take an element that is no longer built out of the world: every body costs each query its
        bounding-box update, switched off or not, so a partial structure of k bars costs k, not the
        whole design (its bodies are made again, from the kept shapes, when it is built again)."""
        self._active.pop(element, None)
        for b in self._posed.pop(element, {}).values():  # standing or kept idle for re-posing
            self._remove_body(b)
        design = self._static.pop(element, None)  # dict.pop does not make one
        if design is not None:
            self._remove_body(design)

    def _moving_body(self, element: int) -> int:
        """The dynamic body of an element (held or probed), made on first use, parked far away."""
        b = self._moving.pop(element, None)
        if b is not None:
            self._moving[element] = b  # most recently used last
        else:
            self._require(element)
            self._forget_moving()
            b = pb.createMultiBody(baseMass=1.0, baseCollisionShapeIndex=self._bar_shape[element],
                                   basePosition=[FAR, FAR, FAR], physicsClientId=self._cid)
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=self._cid)
            for k in self._tool_links + self._flange_geom:
                pb.setCollisionFilterPair(b, self.robot, -1, k, 0, physicsClientId=self._cid)
            self._moving[element] = b
            self._moving_bodies.add(b)
            self._body_element[b] = element
        return b

    def _forget_moving(self) -> None:
        """Remove the least recently used moving bodies but the held one, keeping ``MOVING_KEPT`` - 1:
        every body costs each collision query its bounding-box update, parked or not."""
        for e in list(self._moving):
            if len(self._moving) < MOVING_KEPT:
                break
            if e == self._held:
                continue
            self._remove_body(self._moving.pop(e))

    def _remove_body(self, b: int) -> None:
        """Take a dynamic or posed body out of the world and forget it (PyBullet reuses its id)."""
        pb.removeBody(b, physicsClientId=self._cid)
        self._moving_bodies.discard(b)
        for memo in (self._body_element, self._aabb, self._slack, self._chord):
            memo.pop(b, None)
        self._names.pop((b, -1), None)
        self._geometry_changes += 1

    def _require(self, element: int) -> None:
        if self.network is None:
            raise KinematicsError("this CollisionWorld has no bar network; pass network= to use elements")
        if element not in self._bar_T:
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
        fresh = [p for e in new if (p := poses.get(e)) is not None and "pose" not in p.memo]
        if fresh:  # every bar of a new partial structure stands somewhere new: their body poses at once
            T = bar_frames(np.array([p.start for p in fresh]), np.array([p.end for p in fresh])) @ _BAR_TO_CYL
            for p, at, q in zip(fresh, T[:, :3, 3].tolist(), quaternions(T[:, :3, :3]).tolist()):
                p.memo["pose"] = (tuple(at), tuple(q))   # design length centred on the chord
        for e in self._built - new:
            self._unbuild(e)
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
        self._scene_version += 1

    def _posed_body(self, element: int, p: "BarPose") -> int:
        """The body of ``element`` grown by ``p.grow`` (made on first use), moved onto ``p``'s chord."""
        c = self._cid
        k = max(0, int(math.ceil(float(p.grow) / GROW_STEP - 1e-9)))
        mine = self._posed.setdefault(element, {})
        b = mine.pop(k, None)
        if b is not None:
            mine[k] = b  # most recently used last
        else:
            # the element's other growths, idle (not standing), beyond the most recent: removed
            standing = self._active.get(element, ())
            idle = [g for g, body in mine.items() if body not in standing]
            for g in idle[:max(0, len(idle) - (POSED_KEPT - 1))]:
                self._remove_body(mine.pop(g))
            b = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=self._shape(element, k),
                                   basePosition=[FAR, FAR, FAR],
                                   physicsClientId=c)
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)
            mine[k] = b
            self._body_element[b] = element
            self._names[(b, -1)] = f"element {element}"
        at = p.memo["pose"]  # set_built computes the poses of a partial structure's bars at once
        pb.resetBasePositionAndOrientation(b, at[0], at[1], physicsClientId=c)
        self._chord[b] = (np.asarray(p.start, dtype=float), np.asarray(p.end, dtype=float))
        self._aabb.pop(b, None)
        self._geometry_changes += 1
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
        self._held_cyl = self._held_T @ _BAR_TO_CYL  # held body in the TCP frame
        self._held_half = 0.5 * self.network.bar(self._held).axis.length
        # its axis ends in the TCP frame (homogeneous), tracked along segments
        self._held_ends = [self._held_T @ np.array([s, 0.0, 0.0, 1.0]) for s in (-self._held_half, self._held_half)]
        pb.setCollisionFilterGroupMask(b, -1, G_HELD, M_HELD, physicsClientId=self._cid)
        self._scene_token += 1
        self._scene_version += 1
        self._q_axis = None

    def detach(self) -> None:
        """Release the held element (if any)."""
        self._scene_token += 1
        self._scene_version += 1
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
        q_all = np.array(q, dtype=float).reshape(-1)
        key = (q_all.tobytes(), self._scene_token)
        if key == self._q_key:  # the robot (and what it holds) stands there already (a failed check's second look)
            return
        q = q_all.tolist()
        if len(q) != self.kin.dof:
            raise KinematicsError(f"configuration has {len(q)} values, the cell has {self.kin.dof} joints")
        if self._synth_track:
            T = self._root_T.copy()
            T[:3, 3] += self.kin._track_dir * q[0]
            pos, orn = pose(T)
            pb.resetBasePositionAndOrientation(self.robot, pos, orn, physicsClientId=c)
            q = q[1:]
        pb.resetJointStatesMultiDof(self.robot, self._joint_idx, [[v] for v in q], physicsClientId=c)
        self._q_all = q_all
        self._q_key = key
        self._q_tcp = None  # computed when the rule needs it (held-bar depth, printed part)
        self._q_axis = None  # the held bar's axis ends there, likewise
        self._update_printed()
        if self._held is not None:
            st = pb.getLinkState(self.robot, self._tool0_idx, computeForwardKinematics=True, physicsClientId=c)
            pos, orn = pb.multiplyTransforms(st[4], st[5], self._held_off[0], self._held_off[1])
            pb.resetBasePositionAndOrientation(self._moving[self._held], pos, orn, physicsClientId=c)

    # -- the contact rule ------------------------------------------------------------------------
    def set_contact(self, contact: Contact = CLEAR) -> None:
        """What the next queries may touch by design (``barcli.collision.contact``); CLEAR by default."""
        if contact.printing_from is not None and contact.element is None:
            raise KinematicsError("a printing contact names no element")
        if contact.printing_from is None and self._pieces_on:
            self._show_pieces(None, 0.0)
        self._contact = contact
        self._scene_token += 1
        self._scene_version += 1

    @property
    def contact(self) -> Contact:
        return self._contact

    def _element_pieces(self, element: int, start: np.ndarray) -> list[tuple[int, float, float]]:
        """Static pieces (<= ``PIECE_LENGTH`` long) of an element, numbered from the end nearest ``start``.

        Both directions share one set of bodies (the pieces of a print from either end are the same
        cylinders), so candidates that alternate the direction of one element do not re-create them.
        """
        bar = self.network.bar(element)
        s, e = np.asarray(bar.axis.start, dtype=float), np.asarray(bar.axis.end, dtype=float)
        forward = float(np.linalg.norm(s - start)) <= float(np.linalg.norm(e - start))
        key = element if forward else -1 - element
        got = self._pieces.get(key)
        if got is not None:
            return got
        twin = self._pieces.get(-1 - key)  # the other direction's numbering of the same bodies
        if twin is None:
            twin = self._make_pieces(element)  # from the start of the axis
            if forward:
                return twin
        L = float(np.linalg.norm(e - s))
        out = [(body, L - b, L - a) for body, a, b in reversed(twin)]
        self._pieces[key] = out
        return out

    def _make_pieces(self, element: int) -> list[tuple[int, float, float]]:
        """An element's pieces, numbered from its axis start (``_pieces[element]``): ceil(L / PIECE_LENGTH)
        cylinders PIECE_LENGTH long, evenly spaced from end to end (overlapping a little), so that the
        pieces ending before a point along the axis cover everything but the last PIECE_LENGTH before it.

        One element's pieces at a time (every body in the world costs each query its bounding-box
        update): the bodies of the element printed before are moved here, not made anew (PyBullet takes
        0.4 ms to make a body, 2 us to move one)."""
        self._show_pieces(None, 0.0)
        self._pieces.clear()
        self._printing.clear()
        bar = self.network.bar(element)
        p0, p1 = (np.asarray(bar.axis.start, dtype=float), np.asarray(bar.axis.end, dtype=float))
        L = float(np.linalg.norm(p1 - p0))
        c, k = self._cid, self.inflate
        # a stub shorter than PIECE_LENGTH is one piece of its own length
        length, n = (L, 1) if L < PIECE_LENGTH else (PIECE_LENGTH, int(math.ceil(L / PIECE_LENGTH)))
        key = (float(bar.radius), length)
        for other in [r for r in self._piece_pool if r != key]:  # one shape's bodies in the world at a time
            for body in self._piece_pool.pop(other):
                self._remove_body(body)
        pool = self._piece_pool.setdefault(key, [])
        if len(pool) < n:
            sid = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=key[0] + k, height=length + 2 * k,
                                          physicsClientId=c)
            # one by one: createMultiBody's batchPositions reports consecutive ids, which PyBullet's reuse of
            # removed bodies' ids breaks
            while len(pool) < n:
                body = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=sid, basePosition=[FAR, FAR, FAR],
                                          physicsClientId=c)
                pb.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=c)
                pool.append(body)
        spacing = (L - length) / (n - 1) if n > 1 else 0.0
        starts = [spacing * i for i in range(n)]
        T = bar_frames(np.array([p0 + (p1 - p0) * (a / L) for a in starts]),
                       np.array([p0 + (p1 - p0) * ((a + length) / L) for a in starts])) @ _BAR_TO_CYL
        out = []
        for body, a, at, q in zip(pool, starts, T[:, :3, 3].tolist(), quaternions(T[:, :3, :3]).tolist()):
            pb.resetBasePositionAndOrientation(body, at, q, physicsClientId=c)
            self._names[(body, -1)] = f"element {element}"
            self._body_element[body] = element
            self._aabb.pop(body, None)
            out.append((body, a, a + length))
        while len(pool) > n + POOL_SPARE:  # a few spare bodies kept, parked, for a longer element
            self._remove_body(pool.pop())
        for body in pool[n:]:
            pb.resetBasePositionAndOrientation(body, [FAR, FAR, FAR], [0.0, 0.0, 0.0, 1.0], physicsClientId=c)
            self._body_element.pop(body, None)
        self._geometry_changes += 1
        self._pieces[element] = out
        return out

    def _show_pieces(self, pieces: Optional[list], upto: float) -> None:
        """Switch on the pieces that end before ``upto`` (m along the print), every other piece off."""
        self._pieces_shown = (None, -1)
        want = {b for b, _, e in pieces if e <= upto + 1e-9} if pieces else set()
        c = self._cid
        for b in self._pieces_on - want:
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)
        for b in want - self._pieces_on:
            pb.setCollisionFilterGroupMask(b, -1, G_STATIC, M_STATIC, physicsClientId=c)
        self._pieces_on = want

    def _update_printed(self) -> None:
        """The part of the element being printed that stands: from the print's start up to the TCP."""
        ct = self._contact
        if ct.printing_from is None:
            return
        key = (ct.element, ct.printing_from)
        got = self._printing.get(key)
        if got is None:  # once per print (until the pieces are made for another element)
            start = np.asarray(ct.printing_from, dtype=float)
            bar = self.network.bar(ct.element)
            p0, p1 = np.asarray(bar.axis.start, dtype=float), np.asarray(bar.axis.end, dtype=float)
            if np.linalg.norm(p1 - start) < np.linalg.norm(p0 - start):
                p0, p1 = p1, p0
            u = (p1 - p0) / np.linalg.norm(p1 - p0)
            pieces = self._element_pieces(ct.element, start)
            got = self._printing[key] = (p0, u, pieces, [e for _, _, e in pieces])
        p0, u, pieces, ends = got
        upto = float((self._tcp_pose()[:3, 3] - p0) @ u)
        # the pieces ending before upto: a prefix of the print's (their ends increase along it)
        n_on = bisect.bisect_right(ends, upto + 1e-9)
        if n_on == self._pieces_shown[1] and pieces is self._pieces_shown[0]:
            return
        self._show_pieces(pieces, upto)
        self._pieces_shown = (pieces, n_on)

    def _tcp_pose(self) -> np.ndarray:
        """TCP pose (4x4, world) of the configuration set last, by our own FK in double precision."""
        if self._q_tcp is None:
            self._q_tcp = self.kin.fk(self._q_all)
        return self._q_tcp

    def _held_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis ends (m, world) of the held bar at the configuration set last, in double precision."""
        if self._q_axis is None:  # once per configuration: every joined-bar contact of the query asks
            half = self._held_half
            T = self._tcp_pose() @ self._held_T
            self._q_axis = (T[:3, 3] - half * T[:3, 0], T[:3, 3] + half * T[:3, 0])
        return self._q_axis

    def _requirement(self, a: int, la: int, b: int, lb: int, point_b) -> Optional[float]:
        """The smallest signed distance (m) the rule allows between two bodies' parts, None: any.

        Robot against robot or held bar: 0 (self-collision is overlap); robot, tool or held bar
        against anything static: ``clearance``, unless the phase's kind allows the contact by design
        (None) or, in a nozzle phase, asks only that no part but the tip touches anything built (0).
        """
        sa, sb = self._is_static(a), self._is_static(b)
        if not sa and not sb:
            return 0.0
        if sa:  # the static body second
            a, la, b, lb = b, lb, a, la
        ct = self._contact
        ea = self._body_element.get(a) if a in self._moving_bodies else None
        eb = self._body_element.get(b)
        if ea is not None and ea == eb:  # a held element meeting its own built copy (it is being placed there)
            return None
        if ct.kind == "insert" and ea is not None and ea == ct.element:
            if eb is not None and self._jc.joined(ea, eb):
                p0, p1 = self._moving_axis(a)
                chord = self._chord.get(b)  # a sagged built bar: measured on its displaced axis, the
                slack = 0.0                 # displacement of its contact point allowed on top
                if chord is not None:
                    js = self._slack.get(b) or {}
                    slack = max((js.get(k, 0.0) for k in self._pair_joints.get((min(ea, eb), max(ea, eb)), ())),
                                default=0.0)
                if self._jc.depth(ea, p0, p1, eb, chord, slack).allowed(self.rule):
                    return None
            elif b == self.floor and ea in self._grounded:
                p0, p1 = self._moving_axis(a)
                now, design = self._jc.floor_depth(ea, p0, p1, float(self.cell.floor_z))
                if now <= design + self.rule.contact_tolerance:
                    return None
        elif ct.kind == "release" and a == self.robot and la in self._tool_links and eb is not None \
                and eb == ct.element:
            return None
        elif ct.kind == "nozzle":
            if a == self.robot and la == self._nozzle_link and eb is not None and ct.element is not None \
                    and (self._jc.at_node(ct.element, eb, np.asarray(point_b))
                         or self._jc.at_crossing(ct.element, eb, point_b, margin=self.inflate)):
                return None
            return 0.0  # while printing nothing else touches what is built (issue 13 names no clearance there)
        return float(self.rule.clearance)

    def _moving_axis(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        e = self._body_element[body]
        if e == self._held:
            return self._held_axis()
        T = self._bar_T[e]  # a probe stands at its design pose
        half = 0.5 * self.network.bar(e).axis.length
        return T[:3, 3] - half * T[:3, 0], T[:3, 3] + half * T[:3, 0]

    def _is_static(self, body: int) -> bool:
        return body != self.robot and body not in self._moving_bodies

    def _contacts(self, ignore: Sequence[int], first_only: bool, fixed: Optional[list] = None
                  ) -> list[tuple[str, str]]:
        """Pairs that break the rule (planner's mode: inflated statics, so d < 0 means closer than clearance).

        ``fixed``: a list that gets, per pair returned, whether neither part is an element (see ``violations``).
        """
        c = self._cid
        pb.performCollisionDetection(physicsClientId=c)
        out: list[tuple[str, str]] = []
        points = pb.getContactPoints(physicsClientId=c)
        if self._mesh_static and self.inflate > 0:  # meshes are not inflated: ask how close they are
            points = list(points)
            movers = [self.robot] + ([self._moving[self._held]] if self._held is not None else [])
            for m in self._mesh_static:
                for r in movers:
                    points.extend(cp for cp in pb.getClosestPoints(r, m, self.inflate, physicsClientId=c)
                                  if cp[8] < self.inflate)
        if not points:
            return out
        # outside a nozzle phase the requirement of a pair of parts does not depend on the contact point
        # (Bullet gives several per pair): asked once per pair and query
        memo: Optional[dict] = {} if self._contact.kind != "nozzle" else None
        meshes = self._mesh_static if self.inflate > 0 else ()
        robot, moving, element_of = self.robot, self._moving_bodies, self._body_element
        clearance = self.rule.clearance
        margin = self.inflate - clearance
        for cp in points:
            d = cp[8]
            a, b = cp[1], cp[2]
            mesh = bool(meshes) and (a in meshes or b in meshes)
            if d >= (self.inflate if mesh else 0.0):
                continue
            if ignore:
                ea, eb = element_of.get(a), element_of.get(b)
                if (ea is not None and ea in ignore) or (eb is not None and eb in ignore):
                    continue
            b_static = b != robot and b not in moving
            static = b_static or (a != robot and a not in moving)
            key = (a, cp[3], b, cp[4])
            if memo is not None and key in memo:
                need = memo[key]
            else:
                need = self._requirement(a, cp[3], b, cp[4], cp[6] if b_static else cp[5])
                if memo is not None:
                    memo[key] = need
            if need is None:
                continue
            # d is measured to the inflated static (true distance ~ d + inflate), to the true mesh, or
            # between robot parts; the planner keeps its margin on top of what the rule needs
            if static and not mesh and d >= need - clearance:
                continue
            if static and mesh and d >= need + margin:
                continue
            if not static and d >= need:
                continue
            out.append((self._name(a, cp[3]), self._name(b, cp[4])))
            if fixed is not None:
                fixed.append(a not in element_of and b not in element_of)
            if first_only:
                break
        return out

    def distances(self, q: Sequence[float], ignore_elements: Sequence[int] = ()) -> list["PairDistance"]:
        """Exact mode: every pair the rule constrains that is closer than ``measure_range``, with its distance.

        Robot self-collision (robot and held bar against robot links) from Bullet's contact points
        (overlap, d < 0); clearance pairs (a robot link, tool part or the held bar against a built
        bar, the printed part of an element, an obstacle or the floor) from a fresh
        ``getClosestPoints`` of every static body whose bounding box comes within ``measure_range``
        of the moving part's. Sorted, the worst (most below its requirement) first.
        """
        if not self.exact:
            raise KinematicsError("distances() needs a CollisionWorld made with exact=True")
        self._set_q(q)
        c = self._cid
        ign = set(int(e) for e in ignore_elements)
        out: list[PairDistance] = []
        pb.performCollisionDetection(physicsClientId=c)
        seen: set = set()
        for cp in pb.getContactPoints(physicsClientId=c):
            a, b = cp[1], cp[2]
            if cp[8] >= 0.0 or self._is_static(a) or self._is_static(b):
                continue
            key = tuple(sorted(((a, cp[3]), (b, cp[4]))))
            if key in seen:
                continue
            seen.add(key)
            out.append(PairDistance(self._name(a, cp[3]), self._name(b, cp[4]), float(cp[8]), 0.0, "self"))
        bodies, lo_s, hi_s = self._static_boxes()
        r = self.measure_range
        movers = [(self.robot, k) for k in self._geom_links()]
        if self._held is not None:
            movers.append((self._moving[self._held], -1))
        boxes = np.array([sum(pb.getAABB(b, k, physicsClientId=c), ()) for b, k in movers]).reshape(-1, 6)
        lo_m, hi_m = boxes[:, :3] - r, boxes[:, 3:] + r
        near = np.all((lo_m[:, None] <= hi_s[None]) & (lo_s[None] <= hi_m[:, None]), axis=2)  # (movers, statics)
        if self.floor is not None:
            near_floor = lo_m[:, 2] <= float(self.cell.floor_z)
        for mover_is_held in (False, True):
            rows = [i for i, (b, _) in enumerate(movers) if (b != self.robot) == mover_is_held]
            if not rows:
                continue
            body = movers[rows[0]][0]
            links = {movers[i][1] for i in rows}
            others = {int(bodies[j]) for j in np.nonzero(near[rows].any(axis=0))[0]}
            if self.floor is not None and near_floor[rows].any():
                others.add(self.floor)
            for o in sorted(others):
                e = self._body_element.get(o)
                if e is not None and e in ign:
                    continue
                best: dict[int, tuple] = {}
                for cp in pb.getClosestPoints(body, o, r, physicsClientId=c):
                    la = cp[3]
                    if la not in links or (o == self.floor and body == self.robot and la in self._floor_exempt):
                        continue
                    if la not in best or cp[8] < best[la][8]:
                        best[la] = cp
                for la, cp in sorted(best.items()):
                    need = self._requirement(body, la, o, -1, cp[6])
                    if need is None:
                        continue
                    out.append(PairDistance(self._name(body, la), self._name(o, -1), float(cp[8]), need,
                                            "clearance" if need > 0 else "touch"))
        out.sort(key=lambda p: (p.distance - p.required, p.a, p.b))
        return out

    def _static_boxes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Static bodies standing now (built bars, the printed part of an element, obstacles; not the floor)
        and their bounding boxes (they never move), for the exact mode's broadphase."""
        key = (frozenset(b for e in self._built for b in self._active.get(e, ())), frozenset(self._pieces_on),
               self._geometry_changes)
        if self._boxes_key != key:
            bodies = sorted({b for e in self._built for b in self._active.get(e, ())} | set(self._pieces_on)
                            | set(self._obstacle_bodies))
            for b in bodies:
                if b not in self._aabb:
                    self._aabb[b] = sum(pb.getAABB(b, -1, physicsClientId=self._cid), ())
            A = np.array([self._aabb[b] for b in bodies], dtype=float).reshape(-1, 6)
            self._boxes = (np.array(bodies, dtype=int), A[:, :3], A[:, 3:])
            self._boxes_key = key
        return self._boxes

    def _name(self, body: int, link: int) -> str:
        n = self._names.get((body, link))
        if n is None and body in self._moving_bodies:
            e = self._body_element[body]
            n = f"held element {e}" if e == self._held else f"element {e}"
        return n or f"body {body} link {link}"

    def is_free(self, q: Sequence[float], ignore_elements: Sequence[int] = ()) -> bool:
        """Does ``q`` keep the contact rule (robot self-collision, tool and held bar vs built bars, obstacles, floor)?"""
        if self.exact:
            return not any(p.violates for p in self.distances(q, ignore_elements))
        self._set_q(q)
        return not self._contacts(tuple(ignore_elements), True)

    def collisions(self, q: Sequence[float], ignore_elements: Sequence[int] = ()) -> list[tuple[str, str]]:
        """Pairs breaking the rule at ``q`` by name, e.g. ``("link_4", "element 12")``, sorted, unique."""
        if self.exact:
            return sorted({(p.a, p.b) for p in self.distances(q, ignore_elements) if p.violates})
        self._set_q(q)
        return sorted(set(tuple(p) for p in self._contacts(tuple(ignore_elements), False)))

    def violations(self, q: Sequence[float], ignore_elements: Sequence[int] = ()) -> list[tuple[str, str, bool]]:
        """``collisions`` with, per pair, whether it breaks the rule in every partial structure: neither
        part is an element (built, printed or held), so it is robot self-collision or the robot against
        an obstacle or the floor, which depends only on ``q`` and the contact kind set (planner's mode;
        the exact mode says False throughout)."""
        if self.exact:
            return [(a, b, False) for a, b in self.collisions(q, ignore_elements)]
        self._set_q(q)
        flags: list[bool] = []
        pairs = self._contacts(tuple(ignore_elements), False, flags)
        out: dict[tuple[str, str], bool] = {}
        for p, f in zip(pairs, flags):
            out[tuple(p)] = out.get(tuple(p), False) or f
        return sorted((a, b, f) for (a, b), f in out.items())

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
        return self._steps_of(np.asarray(q1, dtype=float), np.asarray(q2, dtype=float), resolution, angle_step)[0]

    def _steps_of(self, a: np.ndarray, b: np.ndarray, resolution: float, angle_step: float
                  ) -> tuple[int, Optional[np.ndarray]]:
        """``segment_steps`` n and, when just measured, the TCP poses (n + 1, 4, 4) at the samples
        ``a + (b - a) * (k / n)`` (None when remembered)."""
        # a function of the segment, the spacing and the held bar's grasp only, and planning asks about
        # the same segment often (a motion checked, then verified; transit paths re-checked): kept
        key = (a.tobytes(), b.tobytes(), float(resolution), float(angle_step),
               None if self._held is None else (self._held, self._held_T.tobytes()))
        n = self._steps.get(key)
        if n is not None:
            return n, None
        if len(self._steps) >= STEPS_KEPT:
            self._steps.clear()
        n, T = self._segment_steps(a, b, resolution, angle_step)
        self._steps[key] = n
        return n, T

    def _segment_steps(self, a: np.ndarray, b: np.ndarray, resolution: float, angle_step: float
                       ) -> tuple[int, Optional[np.ndarray]]:
        dq = np.abs(b - a)
        kinds = self.kin.tcp_chain.kinds
        steps = [dq[k] / (resolution if kinds[k] == "prismatic" else angle_step) for k in range(len(dq))]
        n = max(1, int(math.ceil(max(steps) - 1e-12)))
        for _ in range(3):
            t = (np.arange(n + 1, dtype=float) / n)[:, None]  # the samples' own k / n
            T = self.kin.fk_many(a + t * (b - a))
            pts = self._tracked_points(T)
            step = float(np.max(np.linalg.norm(np.diff(pts, axis=0), axis=2)))
            if step <= resolution * (1 + 1e-9):
                return n, T
            n = int(math.ceil(n * step / resolution * 1.05))
        return n, None

    def _tracked_points(self, T: np.ndarray) -> np.ndarray:
        """(m, k, 3): TCP and, when a bar is held, its two axis ends, for TCP poses T (m, 4, 4)."""
        pts = [T[:, :3, 3]]
        if self._held is not None:
            for p in self._held_ends:
                pts.append((T @ p)[:, :3])
        return np.stack(pts, axis=1)

    def segment_free(self, q1: Sequence[float], q2: Sequence[float], resolution: float = DEFAULT_RESOLUTION,
                     angle_step: float = DEFAULT_ANGLE_STEP, ignore_elements: Sequence[int] = (),
                     include_ends: bool = True, checked_at: Optional[tuple[float, float]] = None) -> bool:
        """Is the straight joint-space segment free? Checked at ``segment_steps`` intervals (<= 1 cm of TCP
        and held-bar travel, <= 1 deg per joint by default), midpoints first.

        A segment found free in this very scene (same configurations, nothing changed since) at a
        coarser spacing is re-checked at the new samples only: they are laid to contain the ones known
        free, bit for bit (a multiple of their count, never fewer than the spacing asks). Planning
        re-checks every accepted motion and transit FINE-times finer: a quarter of those samples are known.
        ``checked_at`` (resolution, angle_step): the caller knows the segment free at that spacing in a
        scene equal to the one shown (e.g. a cached path), though the world has shown others since."""
        a = np.asarray(q1, dtype=float)
        b = np.asarray(q2, dtype=float)
        n, T = self._steps_of(a, b, resolution, angle_step)
        ign = tuple(ignore_elements)
        key = (a.tobytes(), b.tobytes(), ign, self._scene_version)
        known = self._free_at.get(key, ())
        if checked_at is not None:
            known = {*known, self._steps_of(a, b, *checked_at)[0]}
        if not known:
            order: tuple[int, ...] = _bisection_order(n)
        elif max(known) >= n:  # found free at this spacing or a finer one
            order = ()
        else:
            n_known = max(known)
            m = -(-n // n_known)
            if m * n_known != n:
                n, T = m * n_known, None  # the TCP poses measured were of other samples
            order = _new_samples_order(n, m)
        if include_ends:
            order = (0, n) + order
        d = b - a
        if self.exact or self._synth_track:
            free = all(self.is_free(a + d * (k / n), ign) for k in order)
        else:
            free = self._samples_free(a, d, n, order, ign, T)
        if free:
            if len(self._free_at) >= STEPS_KEPT:
                self._free_at.clear()
            self._free_at.setdefault(key, set()).add(n)
        return free

    def _samples_free(self, a: np.ndarray, d: np.ndarray, n: int, order: tuple[int, ...], ign: tuple,
                      T: Optional[np.ndarray]) -> bool:
        """``is_free`` of the samples ``a + d * (k / n)`` for k in ``order`` (the same configurations, bit for
        bit) with less work per sample: the configurations made together, and the held bar's poses
        from the TCP poses ``T`` of the samples (``_steps_of``; else from FK of the samples left once
        ``FEW_SAMPLES`` are free, before that from PyBullet's flange frame); while printing, the part
        printed so far from the same TCP poses (else batched FK). Planner mode, no track."""
        c, robot, jidx, token = self._cid, self.robot, self._joint_idx, self._scene_token
        held = self._held
        body = self._moving[held] if held is not None else None
        reset_joints, reset_base = pb.resetJointStatesMultiDof, pb.resetBasePositionAndOrientation
        m = len(order)
        ks = np.array(order, dtype=float)
        Q = a + d * (ks / n)[:, None]
        rows = Q.tolist()
        pos = orn = None
        printing = None  # TCP poses of the samples, while an element is being printed
        if m and self._contact.printing_from is not None:
            printing = T[np.array(order)] if T is not None else self.kin.fk_many(Q)
        for j in range(m):
            q = Q[j]
            key = (q.tobytes(), token)
            if key != self._q_key:
                reset_joints(robot, jidx, [[v] for v in rows[j]], physicsClientId=c)
                if body is not None:
                    if pos is None and (T is not None or m - j > FEW_SAMPLES) and j >= FEW_SAMPLES:
                        Ts = T[np.array(order[j:])] if T is not None else self.kin.fk_many(Q[j:])
                        pos, orn = self._held_poses(Ts)
                        pos, orn = [None] * j + pos, [None] * j + orn
                    if pos is not None:
                        reset_base(body, pos[j], orn[j], physicsClientId=c)
                    else:
                        st = pb.getLinkState(robot, self._tool0_idx, physicsClientId=c)
                        reset_base(body, *pb.multiplyTransforms(st[4], st[5], self._held_off[0], self._held_off[1]),
                                   physicsClientId=c)
                self._q_all = q
                self._q_key = key
                self._q_tcp = None
                self._q_axis = None
                if printing is not None:
                    self._q_tcp = printing[j]
                    self._update_printed()
            if self._contacts(ign, True):
                return False
        return True

    def _held_poses(self, T: np.ndarray) -> tuple[list, list]:
        """Positions and quaternions (lists) of the held body at TCP poses T (m, 4, 4)."""
        C = self._held_cyl
        m = len(T)
        R = T[:, :3, :3]
        P = (R.reshape(m * 3, 3) @ C[:3, 3]).reshape(m, 3) + T[:, :3, 3]
        Rc = (np.ascontiguousarray(R).reshape(m * 3, 3) @ C[:3, :3]).reshape(m, 3, 3)
        return P.tolist(), quaternions(Rc).tolist()

    def design_conflicts(self, skip=()) -> list[tuple[int, int, float]]:
        """Pairs of bars that are not joined but that the design itself puts closer than ``clearance``
        (the planner's world: than its inflation, clearance + margin): (a, b, gap m) by the exact distance
        of their cylinders, a < b; pairs in ``skip`` (touching by design) left out. The one of each pair
        placed second can never keep the rule at its own final pose."""
        c = self._cid
        limit = self.rule.clearance if self.exact else self.inflate
        out = []
        for a, b, _ in near_unjoined_pairs(self.network, ContactRule(limit), skip):
            bodies = []
            for e in (a, b):
                bodies.append(pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=self._bar_shape[e],
                                                 basePosition=pose(self._bar_T[e] @ _BAR_TO_CYL)[0],
                                                 baseOrientation=pose(self._bar_T[e] @ _BAR_TO_CYL)[1],
                                                 physicsClientId=c))
                pb.setCollisionFilterGroupMask(bodies[-1], -1, 0, 0, physicsClientId=c)
            try:
                cps = pb.getClosestPoints(bodies[0], bodies[1], limit, physicsClientId=c)
            finally:
                for body in bodies:
                    pb.removeBody(body, physicsClientId=c)
            gap = min((float(p[8]) for p in cps), default=None)
            if gap is not None and gap < limit:
                out.append((a, b, gap))
        return out

    def element_free(self, element_id: int, built: Optional[Iterable[int]] = None,
                     ignore_elements: Sequence[int] = ()) -> bool:
        """Does element ``element_id`` at its place in the structure keep the insert rule against the built
        bars (``built``, or the current partial structure), obstacles and floor: joined bars touching at
        their joint no deeper than the design's overlap + tolerance, everything else ``clearance`` away?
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
        contact, self._contact = self._contact, Contact("insert", e)
        try:
            out = []
            if self.exact:  # every standing body, measured afresh
                others = sorted({self._static[x] for x in want} | set(self._obstacle_bodies)
                                | ({self.floor} if self.floor is not None else set()))
                points = [min(cps, key=lambda p: p[8]) for o in others
                          if (cps := pb.getClosestPoints(b, o, self.measure_range, physicsClientId=c))]
            else:
                pb.performCollisionDetection(physicsClientId=c)
                points = [cp for cp in pb.getContactPoints(bodyA=b, physicsClientId=c) if cp[8] < 0.0]
            for cp in points:
                other = self._body_element.get(cp[2])
                if other is not None and (other in ignore_elements or other not in want):
                    continue
                need = self._requirement(b, -1, cp[2], cp[4], cp[6])
                if need is None or (self.exact and cp[8] >= need):
                    continue
                out.append((f"element {e}", self._name(cp[2], cp[4])))
                if first_only:
                    break
        finally:
            self._contact = contact
            pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=c)
            pb.resetBasePositionAndOrientation(b, [FAR, FAR, FAR], [0, 0, 0, 1], physicsClientId=c)
            for x in extra:  # the world's partial structure is left as it was (probed bodies leave it)
                self._remove_body(self._static.pop(x))
            if twin:
                for x in self._active[e]:
                    pb.setCollisionFilterGroupMask(x, -1, G_STATIC, M_STATIC, physicsClientId=c)
            self._scene_version += 1
        return sorted(set(out))


@dataclass(frozen=True)
class PairDistance:
    """Two bodies (by name) the rule constrains, their signed distance (m, < 0 overlapping) and the
    smallest distance the rule allows them (m): ``kind`` "self" (robot self-collision, 0),
    "clearance" (robot, tool or held bar against something built) or "touch" (a nozzle phase: a tool
    part other than the tip, or the robot, against an element, obstacle or the floor: no contact, 0)."""

    a: str
    b: str
    distance: float
    required: float
    kind: str

    @property
    def violates(self) -> bool:
        return self.distance < self.required


@lru_cache(maxsize=4096)
def _bisection_order(n: int) -> tuple[int, ...]:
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
    return tuple(out)


@lru_cache(maxsize=4096)
def _new_samples_order(n: int, m: int) -> tuple[int, ...]:
    """``_bisection_order(n)`` without every m-th sample (those of n / m samples, known already)."""
    return tuple(k for k in _bisection_order(n) if k % m)


def quaternions(R: np.ndarray) -> np.ndarray:
    """(m, 4) PyBullet quaternions (x, y, z, w) of (m, 3, 3) rotation matrices (``bullet.quaternion``'s
    branches, row by row)."""
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    t = m00 + m11 + m22
    d21, d02, d10 = R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]
    s01, s02, s12 = R[:, 0, 1] + R[:, 1, 0], R[:, 0, 2] + R[:, 2, 0], R[:, 1, 2] + R[:, 2, 1]
    out = np.empty((len(R), 4))
    b0 = t > 0
    b1 = ~b0 & (m00 > m11) & (m00 > m22)
    b2 = ~b0 & ~b1 & (m11 > m22)
    b3 = ~(b0 | b1 | b2)
    if b0.any():
        s = 0.5 / np.sqrt(t[b0] + 1.0)
        out[b0] = np.stack([d21[b0] * s, d02[b0] * s, d10[b0] * s, 0.25 / s], axis=1)
    for sel, diag, cols in ((b1, m00 - m11 - m22, 0), (b2, m11 - m00 - m22, 1), (b3, m22 - m00 - m11, 2)):
        if not sel.any():
            continue
        s = 2.0 * np.sqrt(1.0 + diag[sel])
        if cols == 0:
            q = (0.25 * s, s01[sel] / s, s02[sel] / s, d21[sel] / s)
        elif cols == 1:
            q = (s01[sel] / s, 0.25 * s, s12[sel] / s, d02[sel] / s)
        else:
            q = (s02[sel] / s, s12[sel] / s, 0.25 * s, d10[sel] / s)
        out[sel] = np.stack(q, axis=1)
    return out
