"""Geometry in COMPAS 2's own data layout (Point, Vector, Line, Frame), as pydantic types.

Input accepts either the compas envelope (``{"dtype": "compas.geometry/Point", "data": [...]}``)
or the bare data; output is always what ``compas.json_dump`` writes (without ``guid``, so
that files are byte-for-byte deterministic), so ``compas.json_load`` rebuilds compas objects.
Lengths are metres once a document is loaded (see ``BarNetwork.in_metres``).
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    GetJsonSchemaHandler,
    PlainSerializer,
    WithJsonSchema,
    model_serializer,
    model_validator,
)
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import core_schema

FiniteFloat = Annotated[float, Field(allow_inf_nan=False, strict=True)]  # strict: "12.7" and true are not numbers
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False, strict=True)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False, strict=True)]

_TRIPLE_SCHEMA = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}


def _envelope_schema(dtype: str, data_schema: dict) -> dict:
    return {
        "type": "object",
        "properties": {
            "dtype": {"const": dtype},
            "data": data_schema,
            "guid": {"type": "string"},
            "name": {"type": "string"},
        },
        "required": ["dtype", "data"],
    }


def _unwrap(dtype: str):
    def unwrap(value: Any) -> Any:
        if isinstance(value, dict) and "dtype" in value:
            if value.get("dtype") != dtype:
                raise ValueError(f"expected a {dtype.split('/')[-1]} (dtype {dtype!r}), got dtype {value.get('dtype')!r}")
            if "data" not in value:
                raise ValueError(f"{dtype} envelope has no 'data'")
            return value["data"]
        if isinstance(value, np.ndarray):
            return value.tolist()
        return value

    return unwrap


def _check_triple(value: Any) -> Any:
    if isinstance(value, (list, tuple)) and len(value) != 3:
        raise ValueError(f"needs exactly 3 numbers (x, y, z), got {len(value)}")
    return value


# A bare [x, y, z] triple: used inside Line and Frame data, as compas does.
Vec3 = Annotated[
    tuple[FiniteFloat, FiniteFloat, FiniteFloat],
    BeforeValidator(_check_triple),
    BeforeValidator(_unwrap("compas.geometry/Point")),
]

# A standalone point: dumped as a compas Point envelope.
Point = Annotated[
    tuple[FiniteFloat, FiniteFloat, FiniteFloat],
    BeforeValidator(_check_triple),
    BeforeValidator(_unwrap("compas.geometry/Point")),
    PlainSerializer(lambda p: {"dtype": "compas.geometry/Point", "data": [float(c) for c in p]}, return_type=dict),
    WithJsonSchema({"anyOf": [_TRIPLE_SCHEMA, _envelope_schema("compas.geometry/Point", _TRIPLE_SCHEMA)]}),
]

Vector = Annotated[
    tuple[FiniteFloat, FiniteFloat, FiniteFloat],
    BeforeValidator(_check_triple),
    BeforeValidator(_unwrap("compas.geometry/Vector")),
    PlainSerializer(lambda p: {"dtype": "compas.geometry/Vector", "data": [float(c) for c in p]}, return_type=dict),
    WithJsonSchema({"anyOf": [_TRIPLE_SCHEMA, _envelope_schema("compas.geometry/Vector", _TRIPLE_SCHEMA)]}),
]


class _CompasData(BaseModel):
    """Base for geometry stored as a compas envelope; subclasses set ``_dtype``."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    _dtype: str = ""

    @model_validator(mode="before")
    @classmethod
    def _unwrap_envelope(cls, value: Any) -> Any:
        return _unwrap(cls._dtype.default)(value)  # type: ignore[attr-defined]

    @model_serializer(mode="wrap")
    def _wrap_envelope(self, handler: Any) -> dict:
        return {"dtype": self._dtype, "data": handler(self)}

    @classmethod
    def __get_pydantic_json_schema__(cls, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        inner = handler(schema)
        inner = handler.resolve_ref_schema(inner)
        return {"anyOf": [_envelope_schema(cls._dtype.default, dict(inner)), dict(inner)]}  # type: ignore[attr-defined]


class Line(_CompasData):
    """A straight segment, e.g. a bar's axis (metres)."""

    _dtype = "compas.geometry/Line"
    start: Vec3
    end: Vec3

    @property
    def vector(self) -> np.ndarray:
        return np.subtract(self.end, self.start)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.vector))

    @property
    def midpoint(self) -> np.ndarray:
        return 0.5 * (np.asarray(self.start) + np.asarray(self.end))


class Frame(_CompasData):
    """A right-handed frame: origin and two axes (orthonormalised on use)."""

    _dtype = "compas.geometry/Frame"
    point: Vec3 = (0.0, 0.0, 0.0)
    xaxis: Vec3 = (1.0, 0.0, 0.0)
    yaxis: Vec3 = (0.0, 1.0, 0.0)

    @model_validator(mode="after")
    def _axes_independent(self) -> "Frame":
        x = np.asarray(self.xaxis)
        y = np.asarray(self.yaxis)
        nx, ny = np.linalg.norm(x), np.linalg.norm(y)
        if nx < 1e-12 or ny < 1e-12:
            raise ValueError("frame axes must not be zero vectors")
        if np.linalg.norm(np.cross(x / nx, y / ny)) < 1e-9:
            raise ValueError("frame xaxis and yaxis are parallel")
        return self

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous transform from this frame's coordinates to its parent's."""
        x = np.asarray(self.xaxis, dtype=float)
        x = x / np.linalg.norm(x)
        y = np.asarray(self.yaxis, dtype=float)
        y = y - x * np.dot(x, y)
        y = y / np.linalg.norm(y)
        z = np.cross(x, y)
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, self.point
        return T

    @classmethod
    def from_matrix(cls, T: np.ndarray) -> "Frame":
        T = np.asarray(T, dtype=float)
        return cls(point=tuple(T[:3, 3]), xaxis=tuple(T[:3, 0]), yaxis=tuple(T[:3, 1]))

    @classmethod
    def worldXY(cls) -> "Frame":
        return cls()


def point_segment_distances(p: Any, a: Any, b: Any) -> np.ndarray:
    """Distances (m) from points ``p`` to segments ``a``-``b``, arrays (..., 3) broadcast over leading axes."""
    p, a, b = (np.asarray(v, dtype=float) for v in (p, a, b))
    ab = b - a
    L2 = np.einsum("...i,...i", ab, ab)
    t = np.clip(np.einsum("...i,...i", p - a, ab) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + ab * t[..., None]), axis=-1)


def distance_point_segment(p: Any, a: Any, b: Any) -> float:
    """Distance (m) from one point p to one segment a-b (``point_segment_distances`` for one)."""
    return float(point_segment_distances(p, a, b))


def segment_segment_distances(p1: Any, q1: Any, p2: Any, q2: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest distances (m) between segments p1-q1 and p2-q2, with the parameters s, t in [0, 1] of the
    closest points (p1 + s (q1 - p1), p2 + t (q2 - p2)).

    Arrays (..., 3), broadcast over the leading axes, so thousands of bar pairs are one numpy pass;
    a segment of zero length is a point. Ericson, Real-Time Collision Detection, 5.1.9.
    """
    p1, q1, p2, q2 = (np.asarray(v, dtype=float) for v in (p1, q1, p2, q2))
    if p1.shape == q1.shape == p2.shape == q2.shape == (3,):
        return _segment_pair(p1.tolist(), q1.tolist(), p2.tolist(), q2.tolist())
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    eps = 1e-18
    a_safe = np.where(a > eps, a, 1.0)
    e_safe = np.where(e > eps, e, 1.0)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1.0), 0.0, 1.0), 0.0)
        t = (b * s + f) / e_safe
        lo, hi = t < 0.0, t > 1.0
        s = np.where(lo, np.clip(-c / a_safe, 0.0, 1.0), np.where(hi, np.clip((b - c) / a_safe, 0.0, 1.0), s))
        t = np.clip(t, 0.0, 1.0)
    # degenerate segments (points)
    a0, e0 = a <= eps, e <= eps
    s = np.where(a0, 0.0, np.where(e0, np.clip(-c / a_safe, 0.0, 1.0), s))
    t = np.where(e0, 0.0, np.where(a0, np.clip(f / e_safe, 0.0, 1.0), t))
    c1 = p1 + d1 * s[..., None]
    c2 = p2 + d2 * t[..., None]
    return np.linalg.norm(c1 - c2, axis=-1), s, t


def _dot3(u: list, v: list) -> float:
    """u . v summed as numpy's SIMD dot of three doubles does ((u0 v0 + u2 v2) + u1 v1), so one pair
    gives the same bits as the same pair in a batch."""
    return (u[0] * v[0] + u[2] * v[2]) + u[1] * v[1]


def _unit_clip(x: float) -> float:
    return x if 0.0 <= x <= 1.0 else (0.0 if x < 0.0 else (1.0 if x > 1.0 else x))


def _segment_pair(p1: list, q1: list, p2: list, q2: list) -> tuple[np.float64, np.float64, np.float64]:
    """``segment_segment_distances`` of one pair (lists of 3 floats) in plain floats: the same operations
    in the same order (so the same bits) without numpy's per-call cost, which dominated the contact
    rule's one-pair queries (~60 us each)."""
    d1 = [q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]]
    d2 = [q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]]
    r = [p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]]
    a, e, f, c, b = _dot3(d1, d1), _dot3(d2, d2), _dot3(d2, r), _dot3(d1, r), _dot3(d1, d2)
    eps = 1e-18
    a_safe = a if a > eps else 1.0
    e_safe = e if e > eps else 1.0
    denom = a * e - b * b
    s = _unit_clip((b * f - c * e) / denom) if denom > eps else 0.0
    t = (b * s + f) / e_safe
    if t < 0.0:
        s = _unit_clip(-c / a_safe)
    elif t > 1.0:
        s = _unit_clip((b - c) / a_safe)
    t = _unit_clip(t)
    if a <= eps:
        s = 0.0
    elif e <= eps:
        s = _unit_clip(-c / a_safe)
    if e <= eps:
        t = 0.0
    elif a <= eps:
        t = _unit_clip(f / e_safe)
    w = [(p1[k] + d1[k] * s) - (p2[k] + d2[k] * t) for k in range(3)]
    dist = math.sqrt((w[0] * w[0] + w[1] * w[1]) + w[2] * w[2])
    return np.float64(dist), np.float64(s), np.float64(t)


def segment_segment_distance(p1: Any, q1: Any, p2: Any, q2: Any) -> tuple[float, float, float]:
    """Closest distance (m) between one segment p1-q1 and another p2-q2, with s, t in [0, 1]
    (``segment_segment_distances`` for one pair)."""
    d, s, t = segment_segment_distances(p1, q1, p2, q2)
    return float(d), float(s), float(t)


def bar_frames(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(m, 4, 4) ``bar_frame`` of m axes at once (starts, ends: (m, 3) m), the same frames row by row."""
    p0, p1 = np.asarray(starts, dtype=float).reshape(-1, 3), np.asarray(ends, dtype=float).reshape(-1, 3)
    x = p1 - p0
    L = np.linalg.norm(x, axis=1)
    if np.any(L < 1e-12):
        raise ValueError("a bar axis needs two distinct end points")
    x = x / L[:, None]
    z = np.array([0.0, 0.0, 1.0]) - x * x[:, 2:3]
    vertical = np.linalg.norm(z, axis=1) < 1e-6
    z[vertical] = np.array([1.0, 0.0, 0.0]) - x[vertical] * x[vertical, 0:1]
    z = z / np.linalg.norm(z, axis=1)[:, None]
    T = np.zeros((len(x), 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = x, np.cross(z, x), z, 0.5 * (p0 + p1)
    T[:, 3, 3] = 1.0
    return T


def bar_frame(start: Any, end: Any) -> np.ndarray:
    """4x4 world pose of a bar whose axis runs from ``start`` to ``end`` (m).

    Origin at the axis midpoint, x along the axis (start -> end), z world up made perpendicular to x
    (world x for a vertical bar), y = z x x. The frame grasps, collision bodies and exports share.
    """
    p0, p1 = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    x = p1 - p0
    L = np.linalg.norm(x)
    if L < 1e-12:
        raise ValueError("a bar axis needs two distinct end points")
    x = x / L
    z = np.array([0.0, 0.0, 1.0]) - x * x[2]
    if np.linalg.norm(z) < 1e-6:
        z = np.array([1.0, 0.0, 0.0]) - x * x[0]
    z = z / np.linalg.norm(z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, 0.5 * (p0 + p1)
    return T
