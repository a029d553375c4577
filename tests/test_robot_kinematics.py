"""FK against PyBullet and compas_robots on the same URDF; analytical IK round trips; limits and branches."""

from __future__ import annotations

import math
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet
import pytest

from barcli.errors import KinematicsError
from barcli.model import Frame, RobotCell, RobotModel, Tool
from barcli.robot import RobotKinematics, load_cell
from barcli.robot.urdf import compas_fab_dir, resolved_urdf_element

CELLS = ["abb_irb4600_40_255_track", "abb_irb4600_40_255", "abb_irb120_3_58"]


@pytest.fixture(scope="module", params=CELLS)
def kin(request) -> RobotKinematics:
    return RobotKinematics.from_cell(load_cell(request.param))


def _random_q(kin: RobotKinematics, n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(kin.lower, kin.upper, size=(n, kin.dof))


def test_fk_matches_pybullet(kin: RobotKinematics) -> None:
    """PyBullet computes in double and hands out float32: its tool0 frame must be our FK correctly rounded."""
    el = resolved_urdf_element(kin.urdf.path)
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "robot.urdf"
        f.write_text(ET.tostring(el, encoding="unicode"))
        cid = pybullet.connect(pybullet.DIRECT)
        try:
            base = kin.cell.base_frame.matrix()
            rid = pybullet.loadURDF(str(f), useFixedBase=True, physicsClientId=cid)
            n = pybullet.getNumJoints(rid, physicsClientId=cid)
            info = [pybullet.getJointInfo(rid, i, physicsClientId=cid) for i in range(n)]
            jidx = {i[1].decode(): i[0] for i in info}
            tool0 = next(i[0] for i in info if i[12].decode() == "tool0")
            Q = _random_q(kin, 300, 1)
            F = kin.fk_flange(Q)
            worst_ulp, worst_rot = 0.0, 0.0
            for q, T in zip(Q, F):
                for name, v in zip(kin.joint_names, q):
                    pybullet.resetJointState(rid, jidx[name], float(v), physicsClientId=cid)
                st = pybullet.getLinkState(rid, tool0, computeForwardKinematics=True, physicsClientId=cid)
                p = np.array(st[4])
                R = np.array(pybullet.getMatrixFromQuaternion(st[5])).reshape(3, 3)
                assert np.allclose(base, np.eye(4))
                ulp = np.spacing(np.abs(T[:3, 3]).astype(np.float32)).astype(float)
                worst_ulp = max(worst_ulp, float(np.max((np.abs(p - T[:3, 3]) - 1e-9) / ulp)))
                worst_rot = max(worst_rot, float(np.abs(R - T[:3, :3]).max()))
        finally:
            pybullet.disconnect(cid)
    # within half a float32 ulp (plus 1e-9 m) of our double FK: the same numbers before rounding
    assert worst_ulp <= 0.5
    assert worst_rot < 1e-6  # quaternions come back as float32 too


def test_fk_many_is_fk_to_rounding(kin: RobotKinematics) -> None:
    """The column-by-column batched FK (segment samples) gives each configuration's ``fk`` (one 4x4
    product per joint) to 1e-12, for one configuration and for many."""
    Q = _random_q(kin, 400, 7)
    T = kin.fk_many(Q)
    ref = np.array([kin.fk(q) for q in Q])
    assert T.shape == (400, 4, 4)
    assert np.abs(T - ref).max() < 1e-12
    assert np.abs(kin.fk_many(Q[:1])[0] - ref[0]).max() < 1e-12
    assert np.array_equal(T[:, 3], np.tile([0.0, 0.0, 0.0, 1.0], (400, 1)))


def test_fk_matches_compas_robots(kin: RobotKinematics) -> None:
    """An independent double-precision FK (compas_robots) of the same URDF agrees to 1e-9 m / 1e-9."""
    compas_robots = pytest.importorskip("compas_robots")
    model = compas_robots.RobotModel.from_urdf_file(str(kin.urdf.path))
    worst = 0.0
    for q in _random_q(kin, 50, 2):
        fr = model.forward_kinematics(dict(zip(kin.joint_names, map(float, q))), link_name="tool0")
        T = kin.fk_flange(q)
        worst = max(worst, float(np.abs(np.array(fr.point) - T[:3, 3]).max()),
                    float(np.abs(np.array(fr.xaxis) - T[:3, 0]).max()),
                    float(np.abs(np.array(fr.yaxis) - T[:3, 1]).max()))
    assert worst < 1e-9


def test_tcp_is_flange_times_tool(kin: RobotKinematics) -> None:
    q = _random_q(kin, 5, 3)
    assert np.allclose(kin.fk(q), kin.fk_flange(q) @ kin.cell.tool.tcp_frame.matrix(), atol=1e-12)


def test_paper_cell_home_pose() -> None:
    """IRB 4600 at home (all zeros): flange 1.58 m ahead (0.175+0.331+0.939+0.135), 1.765 m up, tool z along +x."""
    kin = RobotKinematics.from_cell(load_cell("abb_irb4600_40_255_track"))
    assert kin.joint_names == ("track", "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")
    T = kin.fk_flange(np.zeros(7))
    assert np.allclose(T[:3, 3], [1.58, 0.0, 1.765], atol=1e-12)
    assert np.allclose(T[:3, 2], [1, 0, 0], atol=1e-12)
    assert np.allclose(kin.fk(np.zeros(7))[:3, 3], [1.58 + 0.3705, 0, 1.765], atol=1e-12)
    # the track moves the robot along world -y
    assert np.allclose(kin.fk(np.r_[2.0, np.zeros(6)])[:3, 3], [1.9505, -2.0, 1.765], atol=1e-12)
    # ABB product-specification limits and speeds (deg, deg/s)
    assert np.allclose(np.degrees(kin.lower[1:]), [-180, -90, -180, -400, -125, -400])
    assert np.allclose(np.degrees(kin.upper[1:]), [180, 150, 75, 400, 120, 400])
    assert np.allclose(np.degrees(kin.max_velocity[1:]), [175, 175, 175, 250, 250, 360])
    assert kin.lower[0] == 0.0 and kin.upper[0] == 3.6 and kin.max_velocity[0] == 1.0
    assert kin.ik_method == "analytical"


def test_ik_round_trip_10000_poses(kin: RobotKinematics) -> None:
    """FK(IK(pose)) == pose to 1e-6 for every solution of 10,000 reachable poses; the source q is among them."""
    n = 10000
    Q = _random_q(kin, n, 4)
    T = kin.fk(Q)
    sols, owner, missing = [], [], 0
    for i in range(n):
        s = kin.ik(T[i], track=float(Q[i, 0]) if kin.has_track else None)
        if not any(np.abs(x - Q[i]).max() < 1e-6 for x in s):
            missing += 1
        sols.extend(s)
        owner.extend([i] * len(s))
    S = np.array(sols)
    F = kin.fk(S)
    assert np.abs(F[:, :3, 3] - T[owner][:, :3, 3]).max() < 1e-6
    assert np.abs(F[:, :3, :3] - T[owner][:, :3, :3]).max() < 1e-6
    assert missing == 0
    assert np.all(S >= kin.lower - 1e-9) and np.all(S <= kin.upper + 1e-9)
    assert len(S) > 2 * n  # several branches per pose on average


def test_ik_includes_2pi_branches() -> None:
    kin = RobotKinematics.from_cell(load_cell("abb_irb4600_40_255"))
    q = np.array([0.3, 0.2, -0.4, 1.0, 0.8, -2.0])
    sols = kin.ik(kin.fk(q))
    for j4, j6 in [(1.0, -2.0), (1.0 - 2 * math.pi, -2.0), (1.0, -2.0 + 2 * math.pi),
                   (1.0 - 2 * math.pi, -2.0 + 2 * math.pi)]:
        target = q.copy()
        target[3], target[5] = j4, j6
        assert any(np.abs(s - target).max() < 1e-9 for s in sols), (j4, j6)
    # IRB 120 joint 4 is +-160 deg: no 2 pi branch of it, but joint 6 (+-400 deg) has one
    k120 = RobotKinematics.from_cell(load_cell("abb_irb120_3_58"))
    q = np.array([0.1, 0.3, 0.2, 0.5, 0.7, 0.4])
    s120 = k120.ik(k120.fk(q))
    assert any(np.abs(s - (q + [0, 0, 0, 0, 0, -2 * math.pi])).max() < 1e-9 for s in s120)
    assert not any(abs(s[3] - (0.5 - 2 * math.pi)) < 1e-6 for s in s120)


def test_unreachable_poses_give_no_solution(kin: RobotKinematics) -> None:
    far = np.eye(4)
    far[:3, 3] = [10.0, 3.0, 1.0]
    assert kin.ik(far) == []
    below = np.eye(4)
    below[:3, 3] = [0.0, 0.0, -5.0]
    assert kin.ik(below) == []
    if kin.has_track:
        assert kin.ik(kin.fk(np.r_[1.0, np.zeros(6)]), track=5.0) == []  # track value outside the stroke


def test_track_sampling_deterministic_and_valid() -> None:
    kin = RobotKinematics.from_cell(load_cell("abb_irb4600_40_255_track"))
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # tool pointing down
    T[:3, 3] = [1.35, -2.7, 0.3]
    a = kin.ik(T)
    b = kin.ik(T)
    assert a and len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    F = kin.fk(np.array(a))
    assert np.abs(F - T).max() < 1e-9
    tracks = sorted({float(x[0]) for x in a})
    assert 2.7 in [round(t, 9) for t in tracks]  # the deterministic candidate under the target
    c = kin.ik(T, rng=np.random.default_rng(7))
    assert np.abs(kin.fk(np.array(c)) - T).max() < 1e-9
    # ik_closest picks the reference itself when it reaches the pose
    q_ref = a[len(a) // 2]
    assert np.array_equal(kin.ik_closest(T, q_ref), q_ref)


def test_near_ortho_parallel_urdf_is_polished() -> None:
    """compas_fab's own IRB 4600 URDF has joint-6 pitch 1.57076 (not pi/2): closed form + Newton, still exact."""
    urdf = compas_fab_dir() / "data/robot_library/abb_irb4600_40_255/urdf/robot_description.urdf"
    cell = RobotCell(robot=RobotModel(urdf=str(urdf)), tool=Tool(kind="gripper", tcp_frame=Frame(point=(0, 0, 0.2))))
    kin = RobotKinematics.from_cell(cell)
    assert kin.ik_method == "analytical+newton"
    assert 1e-6 < kin.structure.offset_error < 1e-5  # joint 6 misses the wrist centre by ~5 um
    Q = _random_q(kin, 100, 5)
    T = kin.fk(Q)
    for q, t in zip(Q, T):
        s = kin.ik(t)
        assert any(np.abs(x - q).max() < 1e-6 for x in s)
        assert np.abs(kin.fk(np.array(s)) - t).max() < 1e-9


def test_numerical_fallback_for_other_arms(tmp_path: Path) -> None:
    """An arm whose joint 3 is tilted 10 deg (not ortho-parallel) gets the labelled numerical IK."""
    src = (Path(load_cell("abb_irb120_3_58").robot.urdf)).read_text()
    head = '<joint name="joint_3" type="revolute">\n    <parent link="link_2"/>\n    <child link="link_3"/>\n'
    tilted = src.replace(head + '    <origin xyz="0 0 0.27" rpy="0 0 0"/>', head + '    <origin xyz="0 0 0.27" rpy="0.1745 0 0"/>')
    assert tilted != src
    f = tmp_path / "robot.urdf"
    f.write_text(tilted)
    kin = RobotKinematics.from_cell(RobotCell(robot=RobotModel(urdf=str(f)),
                                              tool=Tool(kind="extruder", tcp_frame=Frame(point=(0, 0, 0.1)))))
    assert kin.ik_method == "numerical (damped least squares)"
    q = np.array([0.2, 0.3, -0.2, 0.4, 0.6, 0.1])
    T = kin.fk(q)
    s = kin.ik(T)
    assert s and np.abs(kin.fk(np.array(s)) - T).max() < 1e-9


def test_bad_configuration_length() -> None:
    kin = RobotKinematics.from_cell(load_cell("abb_irb4600_40_255_track"))
    with pytest.raises(KinematicsError, match="7 joints"):
        kin.fk(np.zeros(6))


def test_cell_track_without_urdf_track_matches_catalog_track_cell() -> None:
    """A cell that adds a track to the fixed-base robot model behaves as the catalog URDF with the track."""
    ref = load_cell("abb_irb4600_40_255_track")
    fixed = load_cell("abb_irb4600_40_255")
    mine = fixed.model_copy(update={"track": ref.track, "obstacles": ref.obstacles})
    k_ref = RobotKinematics.from_cell(ref)
    k_mine = RobotKinematics.from_cell(mine)
    assert k_mine.joint_names == k_ref.joint_names
    assert np.array_equal(k_mine.lower, k_ref.lower) and np.array_equal(k_mine.max_velocity, k_ref.max_velocity)
    Q = _random_q(k_ref, 200, 9)
    assert np.abs(k_mine.fk(Q) - k_ref.fk(Q)).max() < 1e-12
    T = k_ref.fk(Q[0])
    a = k_ref.ik(T, track=float(Q[0, 0]))
    b = k_mine.ik(T, track=float(Q[0, 0]))
    assert len(a) == len(b) and np.abs(np.array(a) - np.array(b)).max() < 1e-9


def test_base_frame_moves_the_robot() -> None:
    cell = load_cell("abb_irb120_3_58")
    moved = cell.model_copy(update={"base_frame": Frame(point=(0.5, -0.2, 0.75), xaxis=(0, 1, 0), yaxis=(-1, 0, 0))})
    k0 = RobotKinematics.from_cell(cell)
    k1 = RobotKinematics.from_cell(moved)
    G = moved.base_frame.matrix()
    Q = _random_q(k0, 50, 10)
    assert np.abs(k1.fk(Q) - G @ k0.fk(Q)).max() < 1e-12
    for q in Q[:20]:
        s = k1.ik(k1.fk(q))
        assert any(np.abs(x - q).max() < 1e-9 for x in s)


def test_seeded_track_sampling_is_reproducible() -> None:
    kin = RobotKinematics.from_cell(load_cell("abb_irb4600_40_255_track"))
    T = kin.fk(np.array([1.7, 0.4, 0.3, -0.2, 0.5, 0.6, 0.7]))
    a = kin.ik(T, n_track_samples=12, rng=np.random.default_rng(42))
    b = kin.ik(T, n_track_samples=12, rng=np.random.default_rng(42))
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    tracks = {round(float(x[0]), 12) for x in a}
    assert len(tracks) > 5 and all(0.0 <= t <= 3.6 for t in tracks)
    assert np.abs(kin.fk(np.array(a)) - T).max() < 1e-9


def test_wrist_singular_home_pose(kin: RobotKinematics) -> None:
    """At home (joint 5 = 0, wrist singular) the closed form still returns home itself."""
    home = np.zeros(kin.dof)
    sols = kin.ik(kin.fk(home), track=0.0 if kin.has_track else None)
    assert any(np.abs(s - home).max() < 1e-9 for s in sols)
    assert np.abs(kin.fk(np.array(sols)) - kin.fk(home)).max() < 1e-9
    q = home.copy()
    q[-2] = 1e-7  # next to the singularity
    s = kin.ik(kin.fk(q), track=0.0 if kin.has_track else None)
    assert s and np.abs(kin.fk(np.array(s)) - kin.fk(q)).max() < 1e-9
