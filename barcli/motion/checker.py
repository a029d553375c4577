"""Collision checks of the robot in a scene: one checker per scene, in pybullet_planning's
``get_collision_fn`` style (``checker = collision.checker(scene)``, then ``checker.is_free(q)``).

``CollisionService`` owns the one collision world and shows it the scene a checker asks about
(``world.set_built`` / ``attach`` only when the scene differs from the one shown); checkers are
cheap values. ``check_motion`` re-checks a primitive's ``Motion`` with the rules it records.
"""

from __future__ import annotations

from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from .motions import Motion
from .scene import Held, Scene
from .stats import MotionStats

FIXED_KEPT = 200_000  # configurations remembered as colliding in every scene (then forgotten all at once)
FINE = 4  # accepted Cartesian motions and connections are re-checked this many times finer


class CollisionService:
    """The collision world of one cell and design, checked scene by scene; counts checks in ``stats``.

    ``resolution`` (m of TCP / held-bar travel) and ``angle_step`` (rad per joint) are the
    default spacing of segment checks. ``poses(built)``: where the built bars of a partial
    structure stand (element -> ``barcli.collision.BarPose``, e.g. ``DeformedPoses``; None: the
    design poses), so every scene is checked against its own deformed partial structure.
    """

    def __init__(self, world, kin, stats: MotionStats, resolution: float, angle_step: float,
                 poses: Optional[Callable[[frozenset], Optional[Mapping]]] = None) -> None:
        self.world = world
        self.kin = kin
        self.stats = stats
        self.resolution = resolution
        self.angle_step = angle_step
        self.poses = poses
        self._shown: Optional[Scene] = None  # the scene the world holds now
        # (configuration bytes, contact kind) -> why it breaks the rule in every scene of that kind:
        # robot self-collision or the robot against an obstacle or the floor (``world.violations``)
        self._fixed: dict[tuple[bytes, str], str] = {}

    @property
    def deformed(self) -> bool:
        """Do built bars stand where their partial structure's FEA puts them (so a scene's subset is
        not an easier problem: fewer bars may sag more)?"""
        return self.poses is not None

    def _set_built(self, built: frozenset) -> None:
        if self.poses is None:
            self.world.set_built(sorted(built))
        else:
            with self.stats.timer("deformed_poses"):
                poses = self.poses(frozenset(built))
            self.world.set_built(sorted(built), poses)

    def checker(self, scene: Scene) -> "SceneChecker":
        """The collision function of ``scene``."""
        return SceneChecker(self, scene)

    def show(self, scene: Scene) -> None:
        """Put the world in ``scene`` (built elements standing, the held one attached)."""
        prev = self._shown
        if scene is prev or scene == prev:
            return
        # scenes of one primitive differ often only in what they may touch: rebuild only what changed
        if prev is None or prev.built != scene.built:
            self._set_built(scene.built)
        if prev is None or prev.held != scene.held:
            self._hold(scene.held)
        self.world.set_contact(scene.contact)
        self._shown = scene

    def show_afresh(self, scene: Scene) -> None:
        """Put the world in ``scene``, re-attaching the held element even if it is attached already.

        Re-attaching moves the held bar away and back, which resets PyBullet's contact manifolds
        of it: transit queries holding a bar have always done so, and keeping that keeps plans
        byte-identical to earlier releases (contact points persist between checks otherwise).
        The next check re-shows its scene the same way.
        """
        self._set_built(scene.built)
        self._hold(scene.held)
        self.world.set_contact(scene.contact)
        self._shown = None

    def _hold(self, held: Optional[Held]) -> None:
        """Attach the held element at its grasp (detach when nothing is held)."""
        if held is None:
            self.world.detach()
        else:
            self.world.attach(held.element, held.T_tcp_bar)

    def check_motion(self, motion: Motion, element: int, grasp_T: Optional[np.ndarray], built,
                     resolution: Optional[float] = None, angle_step: Optional[float] = None,
                     endpoints_only: bool = False, segments_only: bool = False) -> str:
        """Why ``motion`` is not collision-free against ``built`` ("" if it is), with its own rules.

        Every configuration is checked, and (unless ``endpoints_only``) every segment between
        consecutive ones at ``resolution`` (m) and ``angle_step`` (rad); None: the service's spacing.
        ``segments_only``: the configurations were already checked with the same rules.
        ``grasp_T``: the element in the TCP frame while the motion holds it.
        """
        held = Held(element, grasp_T) if (motion.held and grasp_T is not None) else None
        stands = frozenset(built) | set(motion.extra_obstacles)
        check = self.checker(Scene(stands, held, motion.contact))
        first = check if motion.first_contact is None else self.checker(Scene(stands, held, motion.first_contact))
        n = len(motion.configs)
        for k, q in enumerate(motion.configs if not segments_only else ()):
            why = (first if k == 0 else check).reason(q)
            if why:
                return f"{why} at configuration {k}/{n - 1}"
        if endpoints_only:
            return ""
        for k in range(n - 1):
            # every configuration was checked with the checker of the segment that starts there, so a
            # segment's ends need no second query, but the first segment's far end when the first
            # configuration has a rule of its own
            ends = k == 0 and first is not check
            if not (first if k == 0 else check).segment_free(motion.configs[k], motion.configs[k + 1], resolution,
                                                             angle_step, ends=ends):
                return f"collision between configurations {k} and {k + 1}"
        return ""

    def verify_motion(self, motion: Motion, element: int, grasp_T: Optional[np.ndarray], built) -> str:
        """``check_motion`` of an accepted motion's segments at ``FINE``-times finer spacing: catches
        grazes (tens of micrometres deep) that fall between the planning samples."""
        return self.check_motion(motion, element, grasp_T, built, resolution=self.resolution / FINE,
                                 angle_step=self.angle_step / FINE, segments_only=True)


class SceneChecker:
    """Collision function of one scene: configuration and segment checks against it."""

    def __init__(self, service: CollisionService, scene: Scene) -> None:
        self.service = service
        self.scene = scene

    def reason(self, q: np.ndarray, ignore: Sequence[int] = ()) -> str:
        """Why configuration ``q`` is not free (outside the joint limits or colliding), "" if it is.

        A pair that collides whatever is built (no element in it: robot self-collision, an obstacle,
        the floor) is named first, and remembered: asked again in any scene of the same contact kind,
        ``q`` gets the same answer without a collision query.
        """
        svc = self.service
        svc.stats.collision_checks += 1
        if not svc.kin.within_limits(q):
            return "outside joint limits"
        key = (np.asarray(q, dtype=float).tobytes(), self.scene.contact.kind)
        why = svc._fixed.get(key)
        if why is not None:
            svc.stats.fixed_hits += 1
            return why
        svc.show(self.scene)
        pairs = svc.world.violations(q, ignore_elements=tuple(ignore))  # one collision query, free or not
        if not pairs:
            return ""
        fixed = [(a, b) for a, b, f in pairs if f]
        if fixed:
            why = "{} vs {}".format(*fixed[0])
            if len(svc._fixed) >= FIXED_KEPT:
                svc._fixed.clear()
            svc._fixed[key] = why
            return why
        a, b, _ = pairs[0]
        return f"{a} vs {b}"

    def fixed(self, q: np.ndarray, ask: bool = True) -> str:
        """Why ``q`` breaks the rule whatever is built (outside the joint limits, robot self-collision,
        an obstacle, the floor: in every scene of this contact kind), "" if it does not or (``ask``
        False) is not known to; ``ask``: check it in this scene when not known."""
        svc = self.service
        if not svc.kin.within_limits(q):
            return "outside joint limits"
        key = (np.asarray(q, dtype=float).tobytes(), self.scene.contact.kind)
        why = svc._fixed.get(key)
        if why is None and ask:
            self.reason(q)
            why = svc._fixed.get(key)
        return why or ""

    def is_free(self, q: np.ndarray) -> bool:
        """Is ``q`` collision-free (joint limits not checked: the sampler keeps within them)?"""
        svc = self.service
        svc.stats.collision_checks += 1
        if (np.asarray(q, dtype=float).tobytes(), self.scene.contact.kind) in svc._fixed:
            svc.stats.fixed_hits += 1
            return False
        svc.show(self.scene)
        return bool(svc.world.is_free(q))

    def segment_free(self, qa: np.ndarray, qb: np.ndarray, resolution: Optional[float] = None,
                     angle_step: Optional[float] = None, ignore: Sequence[int] = (), ends: bool = True,
                     checked_at: Optional[tuple[float, float]] = None) -> bool:
        """Is the joint-space segment ``qa``-``qb`` free, checked every ``resolution`` m / ``angle_step`` rad?
        ``ends``: its two configurations too (False: checked in this scene already); ``checked_at``: a
        spacing it is known free at in this scene (``CollisionWorld.segment_free``)."""
        svc = self.service
        svc.stats.collision_checks += 1
        svc.show(self.scene)
        return bool(svc.world.segment_free(qa, qb, ignore_elements=tuple(ignore),
                                           resolution=resolution or svc.resolution,
                                           angle_step=angle_step or svc.angle_step, include_ends=ends,
                                           checked_at=checked_at))

