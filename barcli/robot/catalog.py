"""The robot catalog (``robots/``) and loading cells: names, variants, safe path resolution.

A catalog cell is a folder ``robots/<name>/`` with ``robot.urdf``, ``robot.srdf``, ``cell.json``
(the default variant, a gripper) and ``extruder.json``. Names: ``<name>`` for the default variant,
``<name>/<tool kind>`` (e.g. ``abb_irb4600_40_255_track/extruder``) for another. A robot
``model`` id in a cell file names a catalog folder whose ``robot.urdf`` is used.

``load_cell`` returns a validated ``RobotCell`` whose paths (URDF, SRDF, mesh shapes) are all
absolute, resolved relative to the cell file and checked not to leave its folder, so the cell
object is self-contained: ``RobotKinematics.from_cell(cell)`` and ``CollisionWorld(cell)`` need
nothing else. The catalog folder is ``$BARCLI_ROBOTS``, else the copy an installed wheel carries
(``barcli/_data/robots``, built from the top-level ``robots/``), else ``robots/`` of this checkout.
A missing or empty catalog is an installation error (``CatalogError``), never an empty list.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..errors import BarcliError, InputError
from ..model import Mesh, RobotCell, load_document, parse_document, read_json

class CatalogError(BarcliError):
    """The robot catalog folder is missing or holds no cell: barcli is installed without it (exit 1)."""

    exit_code = 1


_PACKAGE = Path(__file__).resolve().parents[1]  # the barcli package folder
SHIPPED_CATALOG = _PACKAGE / "_data" / "robots"  # where a wheel carries robots/ (see setup.py)
CHECKOUT_CATALOG = _PACKAGE.parent / "robots"  # the source: robots/ beside barcli/ in a checkout


def catalog_dir() -> Path:
    """Folder holding the catalog cells: ``$BARCLI_ROBOTS``, the wheel's copy, or the checkout's ``robots/``."""
    env = os.environ.get("BARCLI_ROBOTS")
    if env:
        return Path(env)
    if SHIPPED_CATALOG.is_dir():
        return SHIPPED_CATALOG
    if CHECKOUT_CATALOG.is_dir() and (CHECKOUT_CATALOG.parent / "pyproject.toml").is_file():
        return CHECKOUT_CATALOG
    return SHIPPED_CATALOG  # missing: _catalog_root() says so


def _catalog_root() -> Path:
    """``catalog_dir()`` after checking it holds at least one cell; a ``CatalogError`` otherwise."""
    root = catalog_dir()
    hint = "set BARCLI_ROBOTS to a catalog folder, or reinstall barcli: its wheel carries the catalog"
    if not root.is_dir():
        raise CatalogError(f"robot catalog folder not found ({hint})", where=str(root))
    if not any((p / "cell.json").is_file() for p in root.iterdir() if p.is_dir()):
        raise CatalogError(f"robot catalog holds no cell (no <name>/cell.json; {hint})", where=str(root))
    return root


@dataclass(frozen=True)
class CatalogEntry:
    name: str  # "abb_irb4600_40_255_track" or "abb_irb4600_40_255_track/extruder"
    path: Path
    tool: str
    description: str


def list_cells() -> list[CatalogEntry]:
    """Every cell variant in the catalog, sorted by name (default variant first)."""
    out: list[CatalogEntry] = []
    root = _catalog_root()
    for folder in sorted(p for p in root.iterdir() if p.is_dir() and (p / "cell.json").is_file()):
        files = [folder / "cell.json"] + sorted(f for f in folder.glob("*.json") if f.name != "cell.json")
        for f in files:
            cell = load_document(f, "RobotCell")
            assert isinstance(cell, RobotCell)
            name = folder.name if f.name == "cell.json" else f"{folder.name}/{f.stem}"
            out.append(CatalogEntry(name, f, cell.tool.kind, str(cell.meta.get("description", cell.name))))
    return out


def find_cell(name: str, tool: Optional[str] = None) -> Path:
    """Path of a catalog cell by name (``<name>`` or ``<name>/<variant>``), or of a tool variant of it."""
    base, _, variant = name.partition("/")
    if tool is not None and variant and variant != tool:
        raise InputError(f"cell name {name!r} names variant {variant!r} but tool={tool!r} was asked", where=name)
    variant = variant or tool or ""
    root = _catalog_root()
    folder = root / base
    if not base or "/" in variant or base.startswith(".") or not (folder / "cell.json").is_file():
        known = ", ".join(e.name for e in list_cells()) or "none"
        raise InputError(f"no such robot cell in the catalog {root} (cells: {known})", where=name)
    if not variant:
        return folder / "cell.json"
    f = folder / f"{variant}.json"
    if f.is_file():
        return f
    default = load_document(folder / "cell.json", "RobotCell")
    if isinstance(default, RobotCell) and default.tool.kind == variant:
        return folder / "cell.json"
    variants = [p.stem for p in folder.glob("*.json") if p.name != "cell.json"]
    raise InputError(f"cell {base!r} has no variant {variant!r} (variants: {', '.join(['default'] + variants)})",
                     where=name)


def resolve_path(folder: Path, rel: str, where: str) -> Path:
    """``rel`` (relative to ``folder``) as an absolute path; refuses absolute paths and ones leaving ``folder``."""
    if not rel:
        raise InputError("empty path", where=where)
    if rel.startswith("package://"):
        from .urdf import compas_fab_dir

        pkg, _, sub = rel[len("package://"):].partition("/")
        if pkg != "compas_fab":
            raise InputError(f"only package://compas_fab/... is known here, not {rel!r}", where=where)
        root = compas_fab_dir()
        p = (root / sub).resolve()
    else:
        if Path(rel).is_absolute() or rel.startswith("file://"):
            raise InputError(f"absolute path {rel!r} not allowed: paths in a cell file are relative to it", where=where)
        root = folder.resolve()
        p = (folder / rel).resolve()
    try:
        p.relative_to(root)
    except ValueError:
        raise InputError(f"path {rel!r} leaves the cell's folder {root}", where=where) from None
    if not p.is_file():
        raise InputError(f"file not found: {p}", where=where)
    return p


def _resolve_shape(shape, folder: Path, where: str):
    if isinstance(shape, Mesh):
        return shape.model_copy(update={"path": str(resolve_path(folder, shape.path, where + ".path"))})
    return shape


def resolve_cell_paths(cell: RobotCell, folder: Path, where: str = "", root: str = "$.data") -> RobotCell:
    """The cell with every path made absolute (relative to ``folder``, not leaving it); catalog model ids looked up.

    ``root`` is the JSON path of the cell in its file (for error messages).
    """
    w = (f"{where}: " if where else "") + root
    robot = cell.robot
    upd: dict = {}
    if robot.urdf:
        upd["urdf"] = str(resolve_path(folder, robot.urdf, f"{w}.robot.urdf"))
    elif robot.model:
        mfolder = _catalog_root() / robot.model
        if robot.model.startswith(".") or "/" in robot.model or not (mfolder / "robot.urdf").is_file():
            raise InputError(f"unknown robot model {robot.model!r} (catalog: {catalog_dir()})",
                             where=f"{w}.robot.model")
        upd["urdf"] = str((mfolder / "robot.urdf").resolve())
        if not robot.srdf and (mfolder / "robot.srdf").is_file():
            upd["srdf"] = str((mfolder / "robot.srdf").resolve())
    if robot.srdf:
        upd["srdf"] = str(resolve_path(folder, robot.srdf, f"{w}.robot.srdf"))
    tool = cell.tool.model_copy(update={"collision": [
        _resolve_shape(s, folder, f"{w}.tool.collision[{k}]") for k, s in enumerate(cell.tool.collision)]})
    obstacles = [_resolve_shape(s, folder, f"{w}.obstacles[{k}]") for k, s in enumerate(cell.obstacles)]
    return cell.model_copy(update={"robot": robot.model_copy(update=upd), "tool": tool, "obstacles": obstacles})


def load_cell(name_or_path: str | os.PathLike, tool: Optional[str] = None) -> RobotCell:
    """A validated cell from a file path or a catalog name (``tool`` picks a variant by tool kind).

    Strings ending in ``.json`` or naming an existing file are paths; others are catalog names.
    """
    s = str(name_or_path)
    p = Path(s)
    if s.endswith(".json") or p.is_file():
        path = p
    else:
        path = find_cell(s, tool)
    doc = read_json(path)
    cell = parse_document(doc, "RobotCell", where=str(path))[1]
    assert isinstance(cell, RobotCell)
    if tool is not None and cell.tool.kind != tool and path == p:
        raise InputError(f"cell file has a {cell.tool.kind}, not a {tool}", where=str(path))
    root = "$.data" if isinstance(doc, dict) and "dtype" in doc else "$"
    return resolve_cell_paths(cell, path.resolve().parent, str(path), root)


def cell_urdf_path(cell: RobotCell) -> Path:
    """The URDF of a cell: its (absolute or cwd-relative) ``robot.urdf``, or the catalog model's."""
    if cell.robot.urdf:
        return Path(cell.robot.urdf)
    return resolve_cell_paths(cell, Path.cwd()).robot.urdf  # type: ignore[return-value]


def cell_srdf_path(cell: RobotCell) -> Optional[Path]:
    """The SRDF of a cell, if it has one (explicit, or the catalog model's)."""
    if cell.robot.srdf:
        return Path(cell.robot.srdf)
    if cell.robot.model and not cell.robot.urdf:
        s = resolve_cell_paths(cell, Path.cwd()).robot.srdf
        return Path(s) if s else None
    return None
