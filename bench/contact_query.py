"""Cost of one PyBullet contact query against the number of static bodies in the world (issue 14).

A sphere moves (resetBasePositionAndOrientation) far from, then inside, a cloud of static 3 mm x 3 cm
cylinders (the size of an extrusion element). Two ways to ask what it touches:
- ``full``: ``performCollisionDetection`` + ``getContactPoints``, as barcli's collision world asks;
- ``broadphase``: ``getOverlappingObjects`` of the sphere's bounding box, then ``getClosestPoints``
  for those bodies only.

Run: ``python bench/contact_query.py [--sizes 0,100,400,700,1000,2000] [--queries 2000]``.
Prints microseconds per query; no benchmark cases needed.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet as pb


def per_query(fn, queries: int) -> float:
    t = time.perf_counter()
    for k in range(queries):
        fn(k)
    return (time.perf_counter() - t) / queries * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="0,100,400,700,1000,2000", help="static body counts")
    ap.add_argument("--queries", type=int, default=2000)
    args = ap.parse_args(argv)
    c = pb.connect(pb.DIRECT)
    sphere = pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.05, physicsClientId=c)
    mover = pb.createMultiBody(baseMass=1, baseCollisionShapeIndex=sphere, basePosition=[0, 0, 1],
                               physicsClientId=c)
    cyl = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=0.0015, height=0.03, physicsClientId=c)
    rng = np.random.default_rng(0)
    n = 0

    def place(x, y, z):
        pb.resetBasePositionAndOrientation(mover, [x, y, z], [0, 0, 0, 1], physicsClientId=c)

    def full(k, near):
        place(*((0.2, 0.0, 0.1 + 1e-5 * k) if near else (0.5 + 1e-4 * k, 0.0, 1.0)))
        pb.performCollisionDetection(physicsClientId=c)
        pb.getContactPoints(physicsClientId=c)

    def broad(k, near):
        place(*((0.2, 0.0, 0.1 + 1e-5 * k) if near else (0.5 + 1e-4 * k, 0.0, 1.0)))
        lo, hi = pb.getAABB(mover, physicsClientId=c)
        for b, _ in pb.getOverlappingObjects(lo, hi, physicsClientId=c) or ():
            if b != mover:
                pb.getClosestPoints(mover, b, 0.0, physicsClientId=c)

    print("| static bodies | full, far (us) | broadphase, far (us) | full, inside the cloud (us) | broadphase, inside (us) |")
    print("|---|---|---|---|---|")
    for target in [int(s) for s in args.sizes.split(",")]:
        while n < target:
            p = rng.uniform(-0.3, 0.3, 3)
            p[2] = abs(p[2])
            pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=cyl, basePosition=p.tolist(), physicsClientId=c)
            n += 1
        row = [per_query(lambda k: f(k, near), args.queries) for near in (False, True) for f in (full, broad)]
        print(f"| {n} | {row[0]:.1f} | {row[1]:.1f} | {row[2]:.1f} | {row[3]:.1f} |")
    pb.disconnect(c)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
