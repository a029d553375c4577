"""Robot benchmark: analytical IK calls per second and collision-check times with the full Short Arch built.

Run: ``python bench/robot.py [--cases-dir bench/cases] [--n 20000]``. Prints figures; asserts nothing.
Goals on the 2-core machine: >= 20,000 analytical IK calls/s, full-scene check <= 100 us median.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from barcli.collision import CollisionWorld
from barcli.importers.benchmark import BenchmarkCases, default_cases_dir, load_case
from barcli.model import bar_frame
from barcli.robot import RobotKinematics, load_cell

from _cases import need_cases  # bench/_cases.py



class Rate(float):
    """Calls per wall-clock second (best of the repeats), with ``cpu``: calls per CPU second of this process
    (the same work measured without the time other processes on the shared cores take)."""

    cpu: float

    def __format__(self, spec: str) -> str:
        return f"{format(float(self), spec)} ({format(self.cpu, spec)} per CPU s)"


def _rate(fn, items, repeat: int = 3) -> Rate:
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        for x in items:
            fn(x)
        best = min(best, time.perf_counter() - t)
        best_cpu = min(best_cpu, time.process_time() - c)
    r = Rate(len(items) / best)
    r.cpu = len(items) / max(best_cpu, 1e-9)
    return r


def _median_us(fn, items) -> "Median":
    ts, cs = [], []
    for x in items:
        t, c = time.perf_counter_ns(), time.process_time_ns()
        fn(x)
        ts.append(time.perf_counter_ns() - t)
        cs.append(time.process_time_ns() - c)
    m = Median(statistics.median(ts) / 1e3)
    m.cpu = statistics.median(cs) / 1e3
    return m


class Median(float):
    """Median wall-clock microseconds per call, with ``cpu``: median CPU microseconds of this process."""

    cpu: float

    def __format__(self, spec: str) -> str:
        return f"{format(float(self), spec)} us wall, {format(self.cpu, spec)} us CPU"


def bench_ik(n: int) -> None:
    print("== analytical IK (calls/s, best of 3) ==")
    for name in ("abb_irb4600_40_255_track", "abb_irb120_3_58"):
        kin = RobotKinematics.from_cell(load_cell(name))
        rng = np.random.default_rng(0)
        Q = rng.uniform(kin.lower, kin.upper, size=(n, kin.dof))
        T = list(kin.fk(Q))
        if kin.has_track:
            pairs = list(zip(T, Q[:, 0].tolist()))
            r = _rate(lambda x: kin.ik(x[0], track=x[1]), pairs)
            nsol = np.mean([len(kin.ik(t, track=s)) for t, s in pairs[:2000]])
            print(f"{name:26s} ik(T, track=s), all branches      {r:10,.0f} calls/s  ({nsol:.1f} solutions/call)")
            r8 = _rate(lambda t: kin.ik(t), T[: n // 8], repeat=1)
            print(f"{name:26s} ik(T), 8 sampled track values    {r8:10,.0f} calls/s")
        else:
            r = _rate(lambda t: kin.ik(t), T)
            nsol = np.mean([len(kin.ik(t)) for t in T[:2000]])
            print(f"{name:26s} ik(T), all branches               {r:10,.0f} calls/s  ({nsol:.1f} solutions/call)")
        far = np.eye(4)
        far[:3, 3] = [10.0, 3.0, 1.0]
        ru = _rate(lambda t: kin.ik(t, track=0.0 if kin.has_track else None), [far] * n)
        print(f"{name:26s} unreachable pose                  {ru:10,.0f} calls/s")
        F = _rate(lambda q: kin.fk(q), list(Q[:5000]), repeat=1)
        print(f"{name:26s} fk(q) single                      {F:10,.0f} calls/s")
        t = time.perf_counter()
        kin.fk(Q)
        print(f"{name:26s} fk batch of {n}                  {n / (time.perf_counter() - t):10,.0f} poses/s")


def bench_collision(cases_dir: Path, cases: BenchmarkCases, n: int) -> None:
    print("== collision checks, full Short Arch built (39 bars), paper's cell (IRB 4600 + track) ==")
    cell = load_cell("abb_irb4600_40_255_track")
    kin = RobotKinematics.from_cell(cell)
    net = load_case(cases_dir, "SP_arch", cases).network  # placed as bench/cases/cases.json says
    rng = np.random.default_rng(1)
    Q_uniform = list(rng.uniform(kin.lower, kin.upper, size=(n, kin.dof)))
    # configurations holding the last bar near its place: transfer-like queries around the structure
    top = max(net.bars, key=lambda b: b.axis.midpoint[2])
    grasp = np.eye(4)
    grasp[:3, :3] = np.diag([1.0, -1.0, -1.0])
    Q_near = []
    for dz in np.linspace(0.0, 0.5, 40):
        for dy in np.linspace(-0.3, 0.3, 10):
            T = bar_frame(top.axis.start, top.axis.end) @ np.linalg.inv(grasp)
            T[:3, 3] += [0.0, dy, dz]
            Q_near += kin.ik(T)[:4]
    Q_near = Q_near[:n] or Q_uniform
    with CollisionWorld(cell, net, kinematics=kin) as w:
        w.set_built([b.id for b in net.bars if b.id != top.id])
        w.attach(top.id, grasp)
        for label, Q in (("uniform random q", Q_uniform), ("near the structure, bar held", Q_near)):
            free = np.mean([w.is_free(q) for q in Q[:2000]])
            med = _median_us(w.is_free, Q)
            print(f"is_free {label:30s} median {med:5.1f}  ({1e6 / med:8,.0f}/s)  free {100 * free:4.1f} %")
        med = _median_us(w.collisions, Q_near[:2000])
        print(f"collisions (all pairs, names) near              median {med:5.1f}")
        w.detach()
        w.set_built(net.bar_ids)
        med = _median_us(w.is_free, Q_uniform)
        print(f"is_free uniform random q, nothing held           median {med:5.1f}")
        segs = [(Q_near[k], Q_near[k + 1]) for k in range(0, min(len(Q_near) - 1, 400), 2)]
        t = time.perf_counter()
        steps = [w.segment_steps(a, b) for a, b in segs]
        tt = time.perf_counter() - t
        t = time.perf_counter()
        for a, b in segs:
            w.segment_free(a, b)
        ts = time.perf_counter() - t
        print(f"segment_free (<= 1 cm, <= 1 deg): {np.mean(steps):.0f} steps/segment on average, "
              f"{1e3 * ts / len(segs):.2f} ms/segment (step count {1e6 * tt / len(segs):.0f} us)")
        med = _median_us(lambda e: w.element_free(e), net.bar_ids * 20)
        print(f"element_free (bar at its place vs the others)   median {med:5.1f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cases-dir", type=Path, default=default_cases_dir(), help="folder holding cases.json")
    ap.add_argument("--n", type=int, default=20000)
    args = ap.parse_args()
    cases = need_cases(__file__, args.cases_dir, ["SP_arch"])  # the collision checks' structure
    if cases is None:
        return 2
    t = time.perf_counter()
    x = 0
    for i in range(1_000_000):
        x += i
    loop_ns = (time.perf_counter() - t) * 1e3
    print(f"machine: {os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.2f}; "
          f"Python loop {loop_ns:.0f} ns per 'x += i' (other processes on the cores slow every figure below)")
    bench_ik(args.n)
    bench_collision(args.cases_dir, cases, min(args.n, 5000))
    return 0


if __name__ == "__main__":
    sys.exit(main())
