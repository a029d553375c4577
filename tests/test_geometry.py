"""barcli.model.geometry: the one home of segment distances and the bar frame, against independent truth."""

from __future__ import annotations

import numpy as np
import pytest

from barcli.model import bar_frame, bar_frames, point_segment_distances, segment_segment_distance, segment_segment_distances


def _brute_distance(p1, q1, p2, q2) -> float:
    """Closest distance of two segments by dense sampling + local refinement (independent of Ericson)."""
    from scipy.optimize import minimize

    s = np.linspace(0, 1, 201)
    A = p1 + np.outer(s, q1 - p1)
    B = p2 + np.outer(s, q2 - p2)
    D = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=2)
    i, j = np.unravel_index(np.argmin(D), D.shape)
    f = lambda x: float(np.linalg.norm(p1 + x[0] * (q1 - p1) - p2 - x[1] * (q2 - p2)))  # noqa: E731
    res = minimize(f, [s[i], s[j]], bounds=[(0, 1), (0, 1)], method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-12})
    return min(float(res.fun), float(D.min()))


def _random_segments(k: int, seed: int) -> tuple[np.ndarray, ...]:
    """k random segment pairs, the first ones degenerate, parallel, collinear or crossing on purpose."""
    rng = np.random.default_rng(seed)
    P1, Q1, P2, Q2 = (rng.normal(size=(k, 3)) for _ in range(4))
    Q1[0] = P1[0]                    # first segment a point
    Q2[1] = P2[1]                    # second segment a point
    Q1[2], Q2[2] = P1[2], P2[2]      # both points
    off = np.cross(Q1[3] - P1[3], [0.3, -0.2, 0.9])
    off *= 0.3 / np.linalg.norm(off)
    P2[3], Q2[3] = P1[3] + off, Q1[3] + off  # parallel, 0.3 apart
    P2[4], Q2[4] = P1[4] + 0.5 * (Q1[4] - P1[4]), Q1[4] + 0.5 * (Q1[4] - P1[4])  # collinear, overlapping
    P2[5], Q2[5] = Q1[5] + 0.2 * (Q1[5] - P1[5]), Q1[5] + 0.9 * (Q1[5] - P1[5])  # collinear, apart
    P2[6], Q2[6] = Q1[6], P1[6]      # the same segment reversed
    mid = 0.5 * (P1[7] + Q1[7])
    P2[7], Q2[7] = mid - [0.0, 0.0, 1.0], mid + [0.0, 0.0, 1.0]  # crossing through the midpoint
    return P1, Q1, P2, Q2


def test_segment_segment_distances_against_brute_force() -> None:
    k = 240
    P1, Q1, P2, Q2 = _random_segments(k, 7)
    d, s, t = segment_segment_distances(P1, Q1, P2, Q2)
    assert d.shape == s.shape == t.shape == (k,)
    assert np.all((0 <= s) & (s <= 1) & (0 <= t) & (t <= 1))
    # the reported parameters realise the distance
    gap = np.linalg.norm(P1 + s[:, None] * (Q1 - P1) - P2 - t[:, None] * (Q2 - P2), axis=1)
    np.testing.assert_allclose(gap, d, atol=1e-12)
    for m in range(k):
        assert d[m] == pytest.approx(_brute_distance(P1[m], Q1[m], P2[m], Q2[m]), abs=1e-7), m
    assert d[2] == pytest.approx(np.linalg.norm(P1[2] - P2[2]), abs=1e-15)
    assert d[3] == pytest.approx(0.3, abs=1e-12)
    assert d[4] == pytest.approx(0.0, abs=1e-12) and d[6] == pytest.approx(0.0, abs=1e-12)
    assert d[5] == pytest.approx(0.2 * np.linalg.norm(Q1[5] - P1[5]), abs=1e-12)
    assert d[7] == pytest.approx(0.0, abs=1e-12) and s[7] == pytest.approx(0.5) and t[7] == pytest.approx(0.5)


def test_segment_segment_distances_broadcast_over_leading_axes() -> None:
    """(m, 1, 3) against (1, n, 3) is every pair at once: the same numbers as pair by pair."""
    P1, Q1, P2, Q2 = _random_segments(30, 11)
    d, s, t = segment_segment_distances(P1[:, None], Q1[:, None], P2[None, :20], Q2[None, :20])
    assert d.shape == (30, 20)
    for a in range(30):
        ref = segment_segment_distances(np.repeat(P1[a:a + 1], 20, 0), np.repeat(Q1[a:a + 1], 20, 0), P2[:20], Q2[:20])
        np.testing.assert_allclose(d[a], ref[0], atol=1e-15)
    for a, b in [(0, 0), (1, 1), (3, 3), (12, 5), (29, 19)]:
        assert d[a, b] == pytest.approx(_brute_distance(P1[a], Q1[a], P2[b], Q2[b]), abs=1e-7)


def test_segment_segment_distances_one_pair_path() -> None:
    """One pair of (3,) arrays takes a plain-float path: the brute-force distance, and the same bits as
    the pair inside a batch (so the contact rule's one-pair queries agree with batched ones)."""
    P1, Q1, P2, Q2 = _random_segments(240, 7)
    d, s, t = segment_segment_distances(P1, Q1, P2, Q2)
    for m in range(240):
        one = segment_segment_distances(P1[m], Q1[m], P2[m], Q2[m])
        assert all(np.shape(x) == () for x in one)
        assert (float(one[0]), float(one[1]), float(one[2])) == (d[m], s[m], t[m]), m
    for m in (0, 3, 5, 7, 100):
        assert float(segment_segment_distances(P1[m], Q1[m], P2[m], Q2[m])[0]) == pytest.approx(
            _brute_distance(P1[m], Q1[m], P2[m], Q2[m]), abs=1e-7)


def test_one_pair_segment_distance_agrees_with_the_array_one_and_brute_force() -> None:
    """``segment_segment_distance`` (one pair, as floats) against ``segment_segment_distances`` of a batch on
    random pairs with points, parallel, collinear, crossing, near-parallel and 1e-10 m short segments, and
    against dense sampling on some of them."""
    k = 400
    P1, Q1, P2, Q2 = _random_segments(k, 5)
    rng = np.random.default_rng(6)
    for m in range(8, 40):  # nearly parallel: the second one turned by ~1e-9 rad
        P2[m], Q2[m] = P1[m] + [0.1, 0.2, 0.0], Q1[m] + [0.1, 0.2, 0.0] + 1e-9 * rng.normal(size=3)
    for m in range(40, 60):  # one of them 1e-10 m long
        Q1[m] = P1[m] + 1e-10 * rng.normal(size=3)
    d, s, t = segment_segment_distances(P1, Q1, P2, Q2)
    for m in range(k):
        d1, s1, t1 = segment_segment_distance(P1[m], Q1[m], P2[m], Q2[m])
        assert isinstance(d1, float) and 0.0 <= s1 <= 1.0 and 0.0 <= t1 <= 1.0
        assert d1 == pytest.approx(float(d[m]), rel=1e-12, abs=1e-15), m
        gap = np.linalg.norm(P1[m] + s1 * (Q1[m] - P1[m]) - P2[m] - t1 * (Q2[m] - P2[m]))
        assert gap == pytest.approx(d1, abs=1e-12), m
        if m >= 60:  # general position: one closest pair of points, so the same parameters
            assert (s1, t1) == pytest.approx((float(s[m]), float(t[m])), abs=1e-9), m
    for m in list(range(0, 12)) + list(range(40, 44)) + [100, 200, 399]:
        assert segment_segment_distance(P1[m], Q1[m], P2[m], Q2[m])[0] == pytest.approx(
            _brute_distance(P1[m], Q1[m], P2[m], Q2[m]), abs=1e-7), m


def test_point_segment_distances_analytic() -> None:
    a = np.array([[0.0, 0, 0]] * 4)
    b = np.array([[1.0, 0, 0]] * 3 + [[0.0, 0, 0]])  # the last segment is a point
    p = np.array([[0.5, 3.0, 4.0], [-3.0, 4.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 4.0]])
    np.testing.assert_allclose(point_segment_distances(p, a, b), [5.0, 5.0, 1.0, 5.0])


def _expected_frame(start, end) -> np.ndarray:
    """The bar frame built another way: y = up x x normalised (world x instead of up for a vertical bar),
    z = x x y; origin at the midpoint."""
    p0, p1 = np.asarray(start, float), np.asarray(end, float)
    x = (p1 - p0) / np.linalg.norm(p1 - p0)
    y = np.cross([0.0, 0.0, 1.0], x)
    if np.linalg.norm(y) < 1e-6:
        y = np.cross([1.0, 0.0, 0.0], x)
    y /= np.linalg.norm(y)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, np.cross(x, y), 0.5 * (p0 + p1)
    return T


def test_bar_frame_axes_and_roll() -> None:
    """x along the bar, z world-up made perpendicular (world x for vertical bars): the convention the
    grasps and the collision bodies used before (motion.grasps.bar_frame, collision.world.element_frame)."""
    np.testing.assert_allclose(bar_frame((0, 0, 0), (2, 0, 0)), [[1, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(bar_frame((1, 1, 1), (1, 3, 1)), [[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 1], [0, 0, 0, 1]],
                               atol=1e-15)
    np.testing.assert_allclose(bar_frame((1, 2, 3), (1, 2, 4))[:3, :3], [[0, 0, 1], [0, -1, 0], [1, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(bar_frame((1, 2, 4), (1, 2, 3))[:3, :3], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)
    rng = np.random.default_rng(2)
    starts = rng.normal(size=(300, 3))
    ends = starts + rng.normal(size=(300, 3))
    ends[:10] = starts[:10] + [0.0, 0.0, 0.8]                               # vertical
    ends[10:20] = starts[10:20] + rng.normal(size=(10, 3)) * [1e-9, 1e-9, 1]  # all but vertical
    for a, b in zip(starts, ends):
        T = bar_frame(a, b)
        R = T[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 0] * np.linalg.norm(b - a), b - a, atol=1e-12)
        np.testing.assert_allclose(T, _expected_frame(a, b), atol=1e-9)
        assert R[2, 2] >= -1e-6  # z never points down (but for the near-vertical fallback to world x)
    with pytest.raises(ValueError):
        bar_frame((1, 2, 3), (1, 2, 3))
    # all at once: the same frames (vertical and near-vertical bars included), and the same refusal
    np.testing.assert_allclose(bar_frames(starts, ends), [bar_frame(a, b) for a, b in zip(starts, ends)],
                               rtol=0, atol=1e-15)
    with pytest.raises(ValueError):
        bar_frames(starts[:2], np.array([ends[0], starts[1]]))
