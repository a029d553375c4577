"""7-axis kinematics of a robot cell: track + 6R arm, FK of tool0 and TCP, analytical IK.

Configuration vectors: ``[track, j1, ..., j6]`` (metres, radians) for cells with a track, ``[j1, ..., j6]``
for fixed-base cells; ``RobotKinematics.joint_names`` gives the order. Poses are 4x4 homogeneous
matrices in the cell's world frame (metres).
"""

from __future__ import annotations

import math
from itertools import product
from typing import Optional, Sequence

import numpy as np

from ..errors import KinematicsError
from ..model import RobotCell
from .chain import Chain
from .ik import SphericalWristIK, newton_polish
from .urdf import Urdf, parse_urdf

# ABB does not publish joint accelerations; unless a cell sets ``max_accelerations``, barcli assumes
# each joint reaches its maximum speed in 0.25 s (acceleration = 4/s x speed).
DEFAULT_ACCEL_PER_SPEED = 4.0
EXACT_TOL = 1e-9  # structure deviation (rad, m) under which the closed form is used as is
NEAR_TOL = 1e-3  # up to this, closed-form seeds are polished by Newton steps on the exact chain
LIMIT_EPS = 1e-9
TWO_PI = 2.0 * math.pi


def _translation(v: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = v
    return T


def _van_der_corput(n: int) -> np.ndarray:
    out = np.zeros(n)
    for i in range(n):
        k, f, x = i + 1, 0.5, 0.0
        while k:
            x += f * (k & 1)
            k >>= 1
            f *= 0.5
        out[i] = x
    return out


class RobotKinematics:
    """Immutable kinematic model of a cell: limits, FK, analytical IK (see module docstring for units).

    ``ik_method`` says which IK is used: ``"analytical"`` (exact closed form),
    ``"analytical+newton"`` (closed form of a nearly ortho-parallel arm, polished on the exact
    chain), or ``"numerical (damped least squares)"`` for arms without that structure.
    """

    def __init__(self, cell: RobotCell, urdf: Urdf) -> None:
        self.cell = cell
        self.urdf = urdf
        where = str(urdf.path or urdf.name)
        tip = cell.robot.tool0_link or "tool0"
        base_link = cell.robot.base_link or "base_link"
        if base_link not in urdf.links:
            raise KinematicsError(f"base link {base_link!r} not in the URDF", where=where)
        to_base = urdf.chain(base_link)
        arm = urdf.chain(tip, base_link)
        track_joints = [j for j in to_base if j.movable]
        if any(j.type == "prismatic" for j in arm):
            raise KinematicsError("prismatic joint between base link and tool0; put the track before the base link",
                                  where=where)
        arm_moving = [j for j in arm if j.movable]
        track = cell.track
        if len(track_joints) > 1 or (track_joints and track_joints[0].type != "prismatic"):
            raise KinematicsError("only one prismatic track joint may come before the base link", where=where)
        if track_joints and track is None:
            raise KinematicsError(f"the URDF has track joint {track_joints[0].name!r} but the cell has no 'track'",
                                  where=where)
        if track_joints and track_joints[0].name != track.joint_name:
            raise KinematicsError(f"cell track.joint_name {track.joint_name!r} is not the URDF's prismatic joint "
                                  f"{track_joints[0].name!r}", where=where)

        # base_link at track 0 sits at cell.base_frame: fold the URDF part above base_link into it
        root_T_base0 = np.eye(4)
        for j in to_base:
            root_T_base0 = root_T_base0 @ j.origin
        base_frame = cell.base_frame.matrix()
        world_T_root = base_frame @ np.linalg.inv(root_T_base0)

        names: list[str] = []
        kinds: list[str] = []
        axes: list[np.ndarray] = []
        before: list[np.ndarray] = []
        acc = world_T_root.copy()
        if track is not None and not track_joints:
            # the cell's track, not in the URDF: a prismatic joint in the world frame
            names.append(track.joint_name)
            kinds.append("prismatic")
            a = np.asarray(track.axis, dtype=float)
            axes.append(a / np.linalg.norm(a))
            before.append(np.eye(4))
        for j in to_base + arm:
            acc = acc @ j.origin
            if j.movable:
                names.append(j.name)
                kinds.append("prismatic" if j.type == "prismatic" else "revolute")
                axes.append(j.axis.copy())
                before.append(acc)
                acc = np.eye(4)
        flange_after = acc
        self._arm_start = 1 if track is not None else 0
        if len(arm_moving) != 6:
            raise KinematicsError(f"barcli needs a 6-axis arm between {base_link!r} and {tip!r}; found "
                                  f"{len(arm_moving)} moving joints", where=where)
        tcp = cell.tool.tcp_frame.matrix()
        self.tcp_in_flange = tcp
        self._tcp_inv = np.linalg.inv(tcp)
        self.flange_chain = Chain(tuple(names), tuple(kinds), np.array(axes), np.array(before), flange_after)
        self.tcp_chain = Chain(tuple(names), tuple(kinds), np.array(axes), np.array(before), flange_after @ tcp)
        self.joint_names: tuple[str, ...] = tuple(names)
        self.dof = len(names)
        self.has_track = track is not None

        # world pose of base_link as a function of the track value: Trans(d s) G
        if self.has_track:
            first = self.flange_chain
            T0 = first.before[0]
            self._track_dir = T0[:3, :3] @ first.axes[0]
            if np.linalg.norm(self._track_dir - np.asarray(track.axis) / np.linalg.norm(track.axis)) > 1e-6:
                raise KinematicsError(f"URDF track axis in the world {np.round(self._track_dir, 6).tolist()} differs "
                                      f"from the cell's track.axis {list(track.axis)}", where=where)
        else:
            self._track_dir = np.zeros(3)
        self.base_at_zero = base_frame
        self._G_inv = np.linalg.inv(base_frame)

        # arm chain in the base_link frame (for IK)
        arm_before = []
        acc = np.eye(4)
        for j in arm:
            acc = acc @ j.origin
            if j.movable:
                arm_before.append(acc)
                acc = np.eye(4)
        self.arm_chain = Chain(tuple(j.name for j in arm_moving), tuple("revolute" for _ in arm_moving),
                               np.array([j.axis for j in arm_moving]), np.array(arm_before), acc)
        u, p, M = self.arm_chain.joint_frames(np.zeros(6))
        self._zero_pose = (u, p, M)
        st = SphericalWristIK.measure(u, p)
        self.structure = st
        if st.within(EXACT_TOL):
            self.ik_method = "analytical"
        elif st.within(NEAR_TOL):
            self.ik_method = "analytical+newton"
        else:
            self.ik_method = "numerical (damped least squares)"
        self._solver = SphericalWristIK(u, p, M) if self.ik_method != "numerical (damped least squares)" else None
        # limits, speeds, accelerations
        lower, upper, vel = [], [], []
        by_name = urdf.joints
        for n in names:
            if track is not None and n == track.joint_name:
                lower.append(track.stroke[0])
                upper.append(track.stroke[1])
                vel.append(track.max_speed)
                continue
            j = by_name[n]
            lo, hi = (j.lower, j.upper) if j.type != "continuous" else (-4 * math.pi, 4 * math.pi)
            lower.append(lo)
            upper.append(hi)
            vel.append(j.velocity)
        for key, (lo, hi) in cell.joint_limits.items():
            if key not in names:
                raise KinematicsError(f"unknown joint (joints: {', '.join(names)})", where=f"$.joint_limits.{key}")
            if lo >= hi:
                raise KinematicsError("limits must be [lower, upper] with lower < upper", where=f"$.joint_limits.{key}")
            k = names.index(key)
            lower[k], upper[k] = lo, hi
        for key, v in cell.max_speeds.items():
            if key not in names:
                raise KinematicsError(f"unknown joint (joints: {', '.join(names)})", where=f"$.max_speeds.{key}")
            vel[names.index(key)] = v
        for k, v in enumerate(vel):
            if not v > 0:
                raise KinematicsError(f"joint {names[k]!r} has no velocity limit in the URDF; set it in max_speeds",
                                      where=where)
        acc_l = [DEFAULT_ACCEL_PER_SPEED * v for v in vel]
        if track is not None:
            acc_l[0] = track.max_acceleration
        for key, v in cell.max_accelerations.items():
            if key not in names:
                raise KinematicsError(f"unknown joint (joints: {', '.join(names)})",
                                      where=f"$.max_accelerations.{key}")
            acc_l[names.index(key)] = v
        for key in cell.home:
            if key not in names:
                raise KinematicsError(f"unknown joint (joints: {', '.join(names)})", where=f"$.home.{key}")
        self.lower = self._frozen(lower)
        self.upper = self._frozen(upper)
        self.max_velocity = self._frozen(vel)
        self.max_acceleration = self._frozen(acc_l)
        self.home = self._frozen([cell.home.get(n, 0.0) for n in names])
        self._arm_lo = [float(v) for v in self.lower[self._arm_start:]]
        self._arm_hi = [float(v) for v in self.upper[self._arm_start:]]
        # joints whose range reaches past +-pi get their +-2pi branches (ranges up to +-3pi)
        self._arm_wraps = [k for k in range(6) if self._arm_lo[k] < -math.pi or self._arm_hi[k] > math.pi]
        self._arm_plain = [k for k in range(6) if k not in self._arm_wraps]
        offs = np.zeros((3 ** len(self._arm_wraps), 6))
        for r, combo in enumerate(product((-TWO_PI, 0.0, TWO_PI), repeat=len(self._arm_wraps))):
            offs[r, self._arm_wraps] = combo
        self._offs = offs
        self._lo_arr = np.array(self._arm_lo) - LIMIT_EPS
        self._hi_arr = np.array(self._arm_hi) + LIMIT_EPS
        self._plain_lim = tuple((k, self._arm_lo[k] - LIMIT_EPS, self._arm_hi[k] + LIMIT_EPS) for k in self._arm_plain)
        self._wrap_lim = tuple((k, self._arm_lo[k] - LIMIT_EPS, self._arm_hi[k] + LIMIT_EPS) for k in self._arm_wraps)
        self._solver_world: Optional[SphericalWristIK] = None
        # the same closed form with the base frame (track 0) and the TCP folded in: world TCP poses directly
        if self.ik_method == "analytical":
            G = self.base_at_zero
            lo6, hi6 = self._arm_lo, self._arm_hi
            pre = [(lo6[k] - LIMIT_EPS, hi6[k] + LIMIT_EPS) if -math.pi <= lo6[k] and hi6[k] <= math.pi
                   else (-math.inf, math.inf) for k in range(3)]
            u, p, M = self._zero_pose
            self._solver_world = SphericalWristIK(u @ G[:3, :3].T, p @ G[:3, :3].T + G[:3, 3],
                                                  G @ M @ self.tcp_in_flange, pre)

        if any(self._arm_lo[k] < -3 * math.pi or self._arm_hi[k] > 3 * math.pi for k in self._arm_wraps):
            raise KinematicsError("joint ranges beyond +-540 deg are not supported", where=where)
        self._track_grid = _van_der_corput(64)
        self._track_dir_t = tuple(float(v) for v in self._track_dir)
        self._track_lo = float(self.lower[0]) - LIMIT_EPS if self.has_track else 0.0
        self._track_hi = float(self.upper[0]) + LIMIT_EPS if self.has_track else 0.0
        self._limits_eps = (self.lower - LIMIT_EPS, self.upper + LIMIT_EPS)  # what every check asks

    @staticmethod
    def _frozen(v: Sequence[float]) -> np.ndarray:
        a = np.array(v, dtype=float)
        a.setflags(write=False)
        return a

    @classmethod
    def from_cell(cell_cls, cell: RobotCell) -> "RobotKinematics":
        """Kinematics of a cell (its URDF path absolute, as ``load_cell`` returns it, or relative to the cwd)."""
        from .catalog import cell_urdf_path

        return cell_cls(cell, parse_urdf(cell_urdf_path(cell)))

    # -- forward kinematics ----------------------------------------------------------------
    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.dof:
            raise KinematicsError(f"configuration has {q.shape[-1]} values, this cell has {self.dof} joints "
                                  f"({', '.join(self.joint_names)})")
        return q

    def fk(self, q: np.ndarray) -> np.ndarray:
        """TCP pose(s) in the world: (dof,) -> (4, 4), or (m, dof) -> (m, 4, 4)."""
        q = self._check_q(q)
        return self.tcp_chain.fk_one(q) if q.ndim == 1 else self.tcp_chain.fk_batch(q)

    def fk_many(self, q: np.ndarray) -> np.ndarray:
        """TCP poses of many configurations, (m, dof) -> (m, 4, 4): ``fk`` to rounding, faster for many
        (``Chain.fk_many``)."""
        return self.tcp_chain.fk_many(self._check_q(q))

    def fk_flange(self, q: np.ndarray) -> np.ndarray:
        """tool0 (flange) pose(s) in the world, shapes as ``fk``."""
        q = self._check_q(q)
        return self.flange_chain.fk_one(q) if q.ndim == 1 else self.flange_chain.fk_batch(q)

    def base_pose(self, track: float = 0.0) -> np.ndarray:
        """World pose of the arm's base link at a track value (m)."""
        T = self.base_at_zero.copy()
        T[:3, 3] += self._track_dir * track
        return T

    def within_limits(self, q: np.ndarray, eps: float = LIMIT_EPS) -> bool:
        q = self._check_q(q)
        lo, hi = self._limits_eps if eps == LIMIT_EPS else (self.lower - eps, self.upper + eps)
        return bool((q >= lo).all() and (q <= hi).all())

    # -- inverse kinematics ----------------------------------------------------------------
    def _arm_ik(self, T_base_flange: np.ndarray, track: Optional[float] = None) -> list[tuple[float, ...]]:
        """Solutions within limits, +-2pi branches included, for a flange pose in the base frame.

        Tuples of 6 joint values, or 7 with ``track`` in front when it is given.
        """
        if self._solver is None:
            return self._expand(self._numerical_ik(T_base_flange), track)
        base = self._solver.solve(T_base_flange)
        if self.ik_method == "analytical+newton":
            fj = lambda q: self.arm_chain.jacobian(q)  # noqa: E731
            pol = []
            for s in base:
                r = newton_polish(fj, np.array(s), T_base_flange, iters=8)
                if r is not None:
                    pol.append(tuple(math.remainder(float(v), TWO_PI) for v in r))
            base = pol
        return self._expand(base, track)

    def _expand(self, base: list[tuple[float, ...]], track: Optional[float] = None) -> list[tuple[float, ...]]:
        """The solutions within limits, each +-2pi branch of wide joints (j4, j6) included; ``track`` prepended."""
        plain, wraps = self._plain_lim, self._wrap_lim
        off = 0 if track is None else 1
        out: list[tuple[float, ...]] = []
        for s in base:
            ok = True
            for k, lo, hi in plain:
                v = s[k]
                if v < lo or v > hi:
                    ok = False
                    break
            if not ok:
                continue
            lists: list = [(v,) for v in s]
            if off:
                lists.insert(0, (track,))
            for k, lo, hi in wraps:
                v = s[k]
                lists[k + off] = [w for w in (v - TWO_PI, v, v + TWO_PI) if lo <= w <= hi]
            out.extend(product(*lists))
        return out

    def _expand_array(self, base: list[tuple[float, ...]]) -> np.ndarray:
        """``_expand`` in numpy: (k, 6) array of the solutions within limits, +-2pi branches included."""
        if not base:
            return np.zeros((0, 6))
        B = np.array(base)
        X = (B[:, None, :] + self._offs[None]).reshape(-1, 6)
        return X[((X >= self._lo_arr) & (X <= self._hi_arr)).all(axis=1)]

    def _numerical_ik(self, T: np.ndarray, n_seeds: int = 16) -> list[tuple[float, ...]]:
        rng = np.random.default_rng(0)
        lo = np.maximum(np.array(self._arm_lo), -math.pi)
        hi = np.minimum(np.array(self._arm_hi), math.pi)
        fj = lambda q: self.arm_chain.jacobian(q)  # noqa: E731
        sols: list[np.ndarray] = []
        for _ in range(n_seeds):
            r = newton_polish(fj, rng.uniform(lo, hi), T, iters=100, damping=1e-3)
            if r is None:
                continue
            r = np.array([math.remainder(float(v), TWO_PI) for v in r])
            if np.all(r >= np.array(self._arm_lo) - LIMIT_EPS) and np.all(r <= np.array(self._arm_hi) + LIMIT_EPS):
                if not any(np.abs(r - s).max() < 1e-6 for s in sols):
                    sols.append(r)
        return [tuple(s) for s in sols]

    def _flange_in_base(self, T_tcp: np.ndarray, track: float) -> np.ndarray:
        T = np.asarray(T_tcp, dtype=float) @ self._tcp_inv
        if track:
            T = T.copy()
            T[:3, 3] -= self._track_dir * track
        return self._G_inv @ T

    def track_candidates(self, T_tcp: np.ndarray, n: int, rng: Optional[np.random.Generator] = None,
                         first: Optional[float] = None) -> list[float]:
        """Track values to try for a TCP pose: near the target first, then spread (seeded) over the stroke."""
        lo, hi = float(self.lower[0]), float(self.upper[0])
        p = np.asarray(T_tcp)[:3, 3]
        s_star = float(self._track_dir @ (p - self.base_at_zero[:3, 3]))
        cands: list[float] = []

        def add(v: float) -> None:
            v = min(hi, max(lo, v))
            if all(abs(v - c) > 1e-6 for c in cands):
                cands.append(v)

        if first is not None:
            add(first)
        for off in (0.0, -0.25, 0.25, -0.5, 0.5):
            if len(cands) >= n:
                break
            add(s_star + off)
        k = 0
        extra = rng.uniform(lo, hi, size=max(0, n - len(cands)) + 4) if rng is not None else None
        while len(cands) < n and k < 64:
            add(float(extra[k]) if extra is not None and k < len(extra) else lo + (hi - lo) * self._track_grid[k])
            k += 1
        return cands[:n]

    def ik(self, T_tcp_world: np.ndarray, track: Optional[float] = None, n_track_samples: int = 8,
           rng: Optional[np.random.Generator] = None) -> list[np.ndarray]:
        """Every configuration within limits whose TCP reaches the pose (4x4, world), +-2pi branches included.

        Track cells: ``track`` fixes the track (m); None samples ``n_track_samples`` track values
        (deterministic ones near the target, then ``rng``-drawn or low-discrepancy ones).
        Unreachable poses give ``[]``.
        """
        T = np.asarray(T_tcp_world, dtype=float)
        fast = self._solver_world
        if not self.has_track:
            if track is not None and track != 0.0:
                raise KinematicsError("this cell has no track; leave track=None")
            if fast is not None:
                return list(self._expand_array(fast.solve(T)))
            sols = self._arm_ik(self._flange_in_base(T, 0.0))
            return list(np.array(sols)) if sols else []
        if track is not None:
            if not (self._track_lo <= track <= self._track_hi):
                return []
            tracks = [float(track)]
        else:
            tracks = self.track_candidates(T, n_track_samples, rng)
        if fast is not None:
            blocks = []
            for s in tracks:
                d = self._track_dir_t
                A = self._expand_array(fast.solve(T, (d[0] * s, d[1] * s, d[2] * s)))
                if len(A):
                    Z = np.empty((len(A), 7))
                    Z[:, 0] = s
                    Z[:, 1:] = A
                    blocks.append(Z)
            if not blocks:
                return []
            return list(blocks[0] if len(blocks) == 1 else np.concatenate(blocks))
        rows: list[tuple[float, ...]] = []
        for s in tracks:
            rows.extend(self._arm_ik(self._flange_in_base(T, s), s))
        return list(np.array(rows)) if rows else []

    def distance(self, q1: np.ndarray, q2: np.ndarray) -> float:
        """Time-like distance: max over joints of |dq| / max speed (s at full speed)."""
        return float(np.max(np.abs(np.asarray(q1) - np.asarray(q2)) / self.max_velocity))

    def ik_closest(self, T_tcp_world: np.ndarray, q_ref: np.ndarray, track: Optional[float] = None,
                   n_track_samples: int = 8, rng: Optional[np.random.Generator] = None) -> Optional[np.ndarray]:
        """The IK solution nearest ``q_ref`` by ``distance`` (its track value tried first), or None."""
        q_ref = self._check_q(q_ref)
        T = np.asarray(T_tcp_world, dtype=float)
        if self.has_track and track is None:
            sols = []
            for s in self.track_candidates(T, n_track_samples, rng, first=float(q_ref[0])):
                sols.extend(self.ik(T, track=s))
        else:
            sols = self.ik(T, track=track)
        if not sols:
            return None
        d = np.max(np.abs(np.array(sols) - q_ref) / self.max_velocity, axis=1)
        return sols[int(np.argmin(d))]

    def describe(self) -> dict:
        """Plain summary for ``barcli robots show``."""
        return {
            "joints": [
                {"name": n, "lower": float(self.lower[k]), "upper": float(self.upper[k]),
                 "max_velocity": float(self.max_velocity[k]), "max_acceleration": float(self.max_acceleration[k]),
                 "unit": "m" if self.flange_chain.kinds[k] == "prismatic" else "rad"}
                for k, n in enumerate(self.joint_names)],
            "ik": self.ik_method,
            "urdf": str(self.urdf.path) if self.urdf.path else None,
        }
