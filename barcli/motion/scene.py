"""What the robot works among: the built elements, the held one and what it may touch, as a value
(like compas_fab's RobotCellState).

A ``Scene`` is passed by value to whatever checks or plans in it; two equal scenes are the same
collision problem, so a checker made for one serves the other. ``contact`` is the contact rule's
kind of the phase checked in it (``barcli.collision.contact``; CLEAR for transit and transfer).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..collision import CLEAR, Contact


@dataclass(frozen=True)
class Held:
    """The element held by the tool and where: ``T_tcp_bar`` is the bar frame in the TCP frame."""

    element: int
    T_tcp_bar: np.ndarray = field(compare=False, repr=False)
    key: bytes = field(default=b"", repr=False)

    def __post_init__(self) -> None:
        if not self.key:  # equal grasps (to 1 nm) compare equal
            object.__setattr__(self, "key", np.round(np.asarray(self.T_tcp_bar, dtype=float), 9).tobytes())


@dataclass(frozen=True)
class Scene:
    """Elements standing (``built``) and the element held by the tool (``held``, or None)."""

    built: frozenset = frozenset()
    held: Optional[Held] = None
    contact: Contact = CLEAR

    def __post_init__(self) -> None:
        if not isinstance(self.built, frozenset):
            object.__setattr__(self, "built", frozenset(self.built))


def held_by(element: int, T_tcp_bar: Optional[np.ndarray]) -> Optional[Held]:
    """``Held`` of ``element`` with grasp ``T_tcp_bar``, None when there is no grasp (nothing held)."""
    return None if T_tcp_bar is None else Held(element, np.asarray(T_tcp_bar, dtype=float))
