"""The paper's benchmark designs (``bench/cases`` of the repository), set up as the paper planned them.

Everything about a case is data in ``bench/cases/cases.json``, validated here on load: its original
file under ``raw/`` (MIT-licensed, see ``bench/cases/PROVENANCE.md``), the catalog cell it plans in,
its deformation tolerance, where it sits in that cell, the paper's figures and what the reference
implementation did on this project's machine. This module holds no case facts, only the reading.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..errors import InputError, ValidationFailed
from ..model import BarNetwork
from ..model.names import ProcessName
from ..model.documents import findings_from_validation_error, read_json
from .detect import import_file
from .placement import place_network

CASES_FILE = "cases.json"
CASES_DIR_ENV = "BARCLI_SHARED_CASES"  # a folder laid out like bench/cases, instead of the checkout's


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Placement(_Strict):
    """Where a design sits in its cell (coop_assembly's build-plate convention, metres and radians)."""

    build_plate_center: tuple[float, float, float] = Field(
        description="the point the design's base point goes to before the lift, m (world frame of the cell)")
    roll: float = Field(0.0, description="rotation about the base point, rad (R = Rz(yaw) Ry(pitch) Rx(roll))")
    pitch: float = 0.0
    yaw: float = 0.0
    bottom_buffer: float = Field(0.0, ge=0.0, description="extra lift above the build plate, m")
    lift_by_bar_radius: bool = Field(True, description="also lift by the first bar's radius (coop_assembly's rule)")
    source: str = Field(description="where the numbers come from")

    def target(self, network: BarNetwork) -> np.ndarray:
        """Where the base point of ``network`` lands (m)."""
        lift = self.bottom_buffer + (float(network.bars[0].radius) if self.lift_by_bar_radius else 0.0)
        return np.asarray(self.build_plate_center, dtype=float) + np.array([0.0, 0.0, lift])

    def apply(self, network: BarNetwork) -> BarNetwork:
        """The network rotated about its base point and moved so the base point is at ``target``."""
        return place_network(network, self.target(network), roll=self.roll, pitch=self.pitch, yaw=self.yaw)


class PaperFigures(_Strict):
    """What the paper reports for the design."""

    name: str = Field(description="the paper's name for the design")
    planning_minutes: float = Field(gt=0.0, description="the paper's planning time on a laptop, min")


class ReferenceFigures(_Strict):
    """What the reference implementation (coop_assembly's regression planner) did on this project's machine."""

    plan_found: Optional[bool] = None
    search_time_s: Optional[tuple[float, float]] = Field(None, description="fastest and slowest search seen, s")
    gave_up_after_s: Optional[float] = Field(None, gt=0.0, description="when it was stopped without a plan, s")
    note: str = ""
    full_max_deformation_mm: Optional[float] = Field(None, ge=0.0, description="complete structure, mm")
    z_order_worst_mm: Optional[float] = Field(None, ge=0.0, description="worst step along its z build order, mm")

    @field_validator("search_time_s")
    @classmethod
    def _ordered(cls, v: Optional[tuple[float, float]]) -> Optional[tuple[float, float]]:
        if v is not None:
            if min(v) < 0.0:
                raise ValueError("must be two non-negative numbers of seconds")
            if v[0] > v[1]:
                raise ValueError("must be [fastest, slowest]")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> "ReferenceFigures":
        if self.plan_found and self.gave_up_after_s is not None:
            raise ValueError("gave_up_after_s is for runs that found no plan (plan_found false)")
        if self.plan_found is False and self.search_time_s is not None:
            raise ValueError("search_time_s is for runs that found a plan (plan_found true)")
        return self

    def summary(self) -> str:
        """The search time as a table cell: ``74-98``, ``2.8``, ``no (900 s)`` or ``-``."""
        if self.plan_found is False:
            return f"no ({self.gave_up_after_s:g} s)" if self.gave_up_after_s else "no"
        if self.search_time_s is None:
            return "-"
        lo, hi = self.search_time_s
        return f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"


def _relative_file(v: str) -> str:
    p = PurePosixPath(v)
    if not v or p.is_absolute() or "\\" in v or ".." in p.parts or ":" in v:
        raise ValueError("must be a relative path inside the cases folder, with / and no ..")
    return v


class CaseRecord(_Strict):
    """One benchmark case: its files, its cell, its tolerance, its placement and the figures to compare with."""

    process: ProcessName
    neutral: Optional[str] = Field(None, description="the neutral converted file beside cases.json, if any")
    raw: str = Field(description="the original file, relative to raw/")
    cell: str = Field(description="the robot catalog cell it plans in (barcli robots show NAME)")
    tolerance_m: float = Field(gt=0.0, description="max deformation of any partial structure, m")
    tolerance_source: str = Field(description="'paper', or where the default comes from")
    placement: Placement
    paper: Optional[PaperFigures] = None
    reference: Optional[ReferenceFigures] = None

    @field_validator("neutral", "raw")
    @classmethod
    def _inside(cls, v: Optional[str]) -> Optional[str]:
        return v if v is None else _relative_file(v)

    @model_validator(mode="after")
    def _paper_tolerance(self) -> "CaseRecord":
        if self.tolerance_source == "paper" and self.paper is None:
            raise ValueError("tolerance_source is 'paper' but the case has no paper figures")
        return self


class BenchmarkCases(_Strict):
    """The contents of ``cases.json``."""

    about: str
    placement_rule: str
    reference_machine: str
    cases: dict[str, CaseRecord] = Field(min_length=1)


@dataclass(frozen=True)
class BenchmarkCase:
    """A case imported from its original file and placed in its cell."""

    name: str
    process: str
    network: BarNetwork
    cell: str  # catalog name
    tolerance: float  # m
    paper_name: Optional[str]
    paper_minutes: Optional[float]
    record: CaseRecord


def default_cases_dir() -> Path:
    """``$BARCLI_SHARED_CASES`` if set, else ``bench/cases`` of the checkout this package runs from."""
    env = os.environ.get(CASES_DIR_ENV)
    return Path(env) if env else Path(__file__).resolve().parents[2] / "bench" / "cases"


def read_cases(cases_dir: Path | str) -> BenchmarkCases:
    """``cases.json`` of the folder, validated, with every file it names present (one-line errors)."""
    cases_dir = Path(cases_dir)
    path = cases_dir / CASES_FILE
    if not path.is_file():
        raise InputError(f"no benchmark cases here (no {CASES_FILE}); the designs ship in bench/cases of the "
                         f"repository: pass that folder (--cases-dir) or set ${CASES_DIR_ENV}", where=str(cases_dir))
    try:
        cases = BenchmarkCases.model_validate(read_json(path))
    except ValidationError as e:
        found = findings_from_validation_error(e, "$")
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise ValidationFailed(f"{found[0].path}: {found[0].message}{more}", findings=found, where=str(path)) from None
    for name, rec in cases.cases.items():
        for field, rel in (("neutral", rec.neutral), ("raw", "raw/" + rec.raw)):
            if rel is not None and not (cases_dir / rel).is_file():
                raise InputError(f"$.cases.{name}.{field}: file {rel} is missing", where=str(path))
    return cases


def case_names(cases_dir: Path | str) -> list[str]:
    """Names of the cases in the folder's ``cases.json``, sorted."""
    return sorted(read_cases(cases_dir).cases)


def case_record(cases_dir: Path | str, name: str, cases: Optional[BenchmarkCases] = None) -> CaseRecord:
    """The ``cases.json`` record of one case; an unknown name is a one-line error listing the known ones."""
    cases = cases or read_cases(cases_dir)
    if name not in cases.cases:
        raise InputError(f"no case {name!r}; the cases are {', '.join(sorted(cases.cases))}",
                         where=str(Path(cases_dir) / CASES_FILE))
    return cases.cases[name]


def load_case(cases_dir: Path | str, name: str, cases: Optional[BenchmarkCases] = None) -> BenchmarkCase:
    """Import a case from its original file and place it in its cell, as ``cases.json`` says."""
    rec = case_record(cases_dir, name, cases)
    net = rec.placement.apply(import_file(Path(cases_dir) / "raw" / rec.raw))
    return BenchmarkCase(name, rec.process, net, rec.cell, rec.tolerance_m,
                         rec.paper.name if rec.paper else None, rec.paper.planning_minutes if rec.paper else None, rec)

