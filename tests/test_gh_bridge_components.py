"""Grasshopper components: Python 3.9 grammar, standard-library-only gh_bridge, metadata in the
COMPAS componentizer layout, code.py using only declared inputs/outputs, icons, and each
code.py run against stand-in Rhino/Grasshopper modules (RhinoCommon itself is not on CI)."""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

# gh_bridge is not an installed package (it goes to Rhino, not to site-packages): import it from the checkout
_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))

import ast
import builtins
import json
import os
import stat
import sys
import time
import types
from pathlib import Path

import pytest

from barcli.cli.main import main as barcli_main
from barcli.model import dumps_document
from gh_bridge.icons import ICONS, icon_png, png_scanlines, read_png_size

REPO = Path(__file__).resolve().parents[1]
GH = REPO / "gh_bridge"
COMPONENTS = sorted(p for p in (GH / "components").iterdir() if p.is_dir())
SOURCES = sorted(GH.rglob("*.py"))
TYPE_HINTS = {"none", "ghdoc", "float", "bool", "int", "complex", "str", "datetime", "guid", "color", "point",
              "vector", "plane", "interval", "uvinterval", "box", "transform", "line", "circle", "arc", "polyline",
              "rectangle", "curve", "mesh", "surface", "subd", "brep"}
GH_GLOBALS = {"ghenv", "ghdoc"}


def _meta(folder: Path) -> dict:
    return json.loads((folder / "metadata.json").read_text())


def _io(folder: Path) -> tuple[list[str], list[str]]:
    g = _meta(folder)["ghpython"]
    return [p["name"] for p in g["inputParameters"]], [p["name"] for p in g["outputParameters"]]


def test_components_present():
    assert [p.name for p in COMPONENTS] == ["BarNetworkExport", "Batch", "Plan", "PlanImport", "RobotCellExport"]
    assert sorted(ICONS) == [p.name for p in COMPONENTS]


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(GH)))
def test_python39_grammar_and_no_310_apis(path):
    src = path.read_text()
    tree = ast.parse(src, filename=str(path), feature_version=(3, 9))
    future = any(isinstance(n, ast.ImportFrom) and n.module == "__future__" for n in tree.body)
    for node in ast.walk(tree):
        # X | Y in an annotation is evaluated at definition time on 3.9 (without the future import)
        ann = []
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            ann = [a.annotation for a in node.args.args + node.args.kwonlyargs if a.annotation] + \
                  ([node.returns] if node.returns else [])
        elif isinstance(node, ast.AnnAssign):
            ann = [node.annotation]
        for a in ann:
            assert future or not any(isinstance(x, ast.BinOp) and isinstance(x.op, ast.BitOr) for x in ast.walk(a)), \
                f"{path}:{a.lineno}: 'X | Y' annotation needs Python 3.10"
        if isinstance(node, ast.Call):
            kws = {k.arg for k in node.keywords}
            fn = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            assert not (fn == "zip" and "strict" in kws), f"{path}:{node.lineno}: zip(strict=) is 3.10+"
            assert not (fn == "dataclass" and kws & {"slots", "kw_only", "match_args"}), f"{path}:{node.lineno}"
        if isinstance(node, ast.Attribute):
            assert node.attr not in {"pairwise", "bit_count", "aiter", "anext"}, f"{path}:{node.lineno}: 3.10+ API"


@pytest.mark.parametrize("path", [p for p in SOURCES if "components" not in p.parts], ids=lambda p: p.name)
def test_gh_bridge_imports_only_the_standard_library(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        mods = []
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            mods = [node.module]
        for m in mods:
            top = m.split(".")[0]
            assert top in sys.stdlib_module_names or top == "gh_bridge", f"{path.name} imports {m}"


@pytest.mark.parametrize("folder", COMPONENTS, ids=lambda p: p.name)
def test_metadata_follows_the_componentizer_layout(folder):
    meta = _meta(folder)
    for key in ("name", "nickname", "category", "subcategory", "description", "ghpython"):
        assert isinstance(meta.get(key), str if key != "ghpython" else dict) and meta[key], key
    assert meta["category"] == "barcli"
    g = meta["ghpython"]
    assert g["isAdvancedMode"] is False and g["iconDisplay"] in (0, 1, 2)
    for side in ("inputParameters", "outputParameters"):
        names = [p["name"] for p in g[side]]
        assert len(names) == len(set(names)) and all(n.isidentifier() for n in names)
        assert all(p.get("description") for p in g[side])
    for p in g["inputParameters"]:
        assert p["typeHintID"] in TYPE_HINTS and p["scriptParamAccess"] in ("item", "list", "tree")
    assert not set(_io(folder)[0]) & set(_io(folder)[1]), "an input and an output share a name"


class _Names(ast.NodeVisitor):
    """Free names a module reads, and the names it binds at module level."""

    def __init__(self) -> None:
        self.loaded: set[str] = set()
        self.bound: set[str] = set()
        self.module_assigned: set[str] = set()

    def visit_Name(self, node: ast.Name) -> None:
        (self.loaded if isinstance(node.ctx, ast.Load) else self.bound).add(node.id)

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        self.bound.add(node.name)
        self.bound.update(a.arg for a in node.args.args + node.args.kwonlyargs)
        self.generic_visit(node)

    def visit_Lambda(self, node: ast.Lambda) -> None:
        self.bound.update(a.arg for a in node.args.args)
        self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        self.bound.update((a.asname or a.name).split(".")[0] for a in node.names)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        self.bound.update(a.asname or a.name for a in node.names)

    def visit_ExceptHandler(self, node: ast.ExceptHandler) -> None:
        if node.name:
            self.bound.add(node.name)
        self.generic_visit(node)


def _module_level_targets(tree: ast.Module) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.Lambda)):
            continue
        if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                out.update(n.id for n in ast.walk(t) if isinstance(n, ast.Name))
    return out


@pytest.mark.parametrize("folder", COMPONENTS, ids=lambda p: p.name)
def test_code_uses_only_declared_inputs_and_sets_every_output(folder):
    tree = ast.parse((folder / "code.py").read_text(), feature_version=(3, 9))
    v = _Names()
    v.visit(tree)
    inputs, outputs = _io(folder)
    free = v.loaded - v.bound - set(dir(builtins))
    undeclared = free - set(inputs) - GH_GLOBALS
    assert not undeclared, f"{folder.name}/code.py reads names that are no input: {sorted(undeclared)}"
    assert not (set(inputs) & v.bound), f"{folder.name}/code.py overwrites inputs: {sorted(set(inputs) & v.bound)}"
    assert set(inputs) <= v.loaded, f"unused inputs: {sorted(set(inputs) - v.loaded)}"
    missing = set(outputs) - _module_level_targets(tree)
    assert not missing, f"{folder.name}/code.py never sets outputs {sorted(missing)}"
    for line in (folder / "code.py").read_text().splitlines():
        assert not line.startswith("# r:") or "gh_bridge" not in line  # gh_bridge is not on PyPI


@pytest.mark.parametrize("folder", COMPONENTS, ids=lambda p: p.name)
def test_icons_are_24px_pngs_drawn_by_gh_bridge(folder):
    data = (folder / "icon.png").read_bytes()
    assert read_png_size(data) == (24, 24)
    assert png_scanlines(data) == png_scanlines(icon_png(folder.name)), "icon.png is stale: python -m gh_bridge.icons"
    assert len(png_scanlines(data)) == 24 * (1 + 24 * 4)  # RGBA8, one filter byte per row


# -- running code.py against stand-ins for RhinoCommon / Grasshopper ----------------------

class _P3:
    def __init__(self, x, y, z):
        self.X, self.Y, self.Z = float(x), float(y), float(z)


class _Line:
    def __init__(self, a, b):
        self.From, self.To = a, b


class _Polyline(list):
    pass


class _Component:
    def __init__(self):
        self.messages = []
        self.scheduled = []
        self.InstanceGuid = "guid-1"

    def AddRuntimeMessage(self, level, text):
        self.messages.append((level, text))

    def OnPingDocument(self):
        comp = self

        class Doc:
            def ScheduleSolution(self, ms, cb):
                comp.scheduled.append(ms)

        return Doc()

    def ExpireSolution(self, recompute):
        pass


@pytest.fixture()
def rhino(monkeypatch):
    """Minimal Rhino, Grasshopper, scriptcontext and System modules with the names code.py uses."""
    rhino_mod = types.ModuleType("Rhino")
    geom = types.ModuleType("Rhino.Geometry")
    geom.Point3d, geom.Line, geom.Polyline = _P3, _Line, _Polyline
    geom.Brep = type("Brep", (), {})  # no Brep reaches these tests; code.py only checks isinstance
    rhino_mod.Geometry = geom
    rhino_mod.UnitSystem = types.SimpleNamespace(Meters=4, Millimeters=2)
    rhino_mod.RhinoDoc = types.SimpleNamespace(ActiveDoc=types.SimpleNamespace(ModelUnitSystem=4))
    gh = types.ModuleType("Grasshopper")
    kernel = types.ModuleType("Grasshopper.Kernel")
    kernel.GH_RuntimeMessageLevel = types.SimpleNamespace(Error="error", Warning="warning", Remark="remark")
    kernel.GH_Document = types.SimpleNamespace(GH_ScheduleDelegate=lambda f: f)
    gh.Kernel = kernel
    sc = types.ModuleType("scriptcontext")
    sc.sticky = {}
    system = types.ModuleType("System")
    drawing = types.ModuleType("System.Drawing")
    drawing.Color = types.SimpleNamespace(FromArgb=lambda r, g, b: (r, g, b))
    system.Drawing = drawing
    for name, mod in {"Rhino": rhino_mod, "Rhino.Geometry": geom, "Grasshopper": gh, "Grasshopper.Kernel": kernel,
                      "scriptcontext": sc, "System": system, "System.Drawing": drawing}.items():
        monkeypatch.setitem(sys.modules, name, mod)
    return types.SimpleNamespace(sc=sc, doc=rhino_mod.RhinoDoc.ActiveDoc)


def _run(name: str, inputs: dict, component: _Component | None = None) -> tuple[dict, _Component]:
    folder = GH / "components" / name
    ins, outs = _io(folder)
    comp = component or _Component()
    env = {"__name__": "__main__", "ghenv": types.SimpleNamespace(Component=comp)}
    env.update({k: inputs.get(k) for k in ins})
    exec(compile((folder / "code.py").read_text(), str(folder / "code.py"), "exec"), env)
    return {k: env[k] for k in outs}, comp


def test_bar_network_component_writes_a_valid_design(rhino, shared_cases, tmp_path):
    case = json.loads((shared_cases / "SP_arch.json").read_text())
    lines = [_Line(_P3(*b["start"]), _P3(*b["end"])) for b in case["bars"]]
    out, comp = _run("BarNetworkExport", {"Lines": lines, "Radius": [case["bars"][0]["radius"]],
                                          "Grounded": [b["grounded"] for b in case["bars"]], "Name": "SP_arch",
                                          "File": str(tmp_path / "SP_arch.json"), "Write": True})
    assert comp.messages == [] and out["Path"] == str(tmp_path / "SP_arch.json")
    assert len(out["Joints"]) == 111 and len(out["ContactPoints"]) == 222 and len(out["SupportPoints"]) == 8
    assert out["Info"].startswith("39 bars, 111 joints, 8 supports (m)")
    assert barcli_main(["validate", out["Path"]]) == 0
    # millimetre documents are detected from the Rhino units; a bad input is an error message, not a crash
    rhino.doc.ModelUnitSystem = 2
    out, comp = _run("BarNetworkExport", {"Lines": lines[:2], "Radius": [13.0, -1.0], "Grounded": [True]})
    assert comp.messages == [("error", "bar 1: radius must be positive, got -1.0")] and out["Path"] is None


def test_robot_cell_component(rhino, tmp_path):
    plane = types.SimpleNamespace(Origin=_P3(0, 0, 0), XAxis=_P3(1, 0, 0), YAxis=_P3(0, 1, 0))
    box = types.SimpleNamespace(Plane=plane, X=types.SimpleNamespace(T0=0.648, T1=3.087),
                                Y=types.SimpleNamespace(T0=-5.02, T1=-0.635), Z=types.SimpleNamespace(T0=-0.2, T1=0.004))
    mesh = types.SimpleNamespace(GetBoundingBox=lambda accurate: types.SimpleNamespace(Min=_P3(0, 0, 0), Max=_P3(1, 2, 3)))
    face = types.SimpleNamespace(A=0, B=1, C=2, D=2, IsQuad=False)
    tri = types.SimpleNamespace(Vertices=[_P3(3, 0, 0), _P3(4, 0, 0), _P3(3, 1, 0)], Faces=[face])
    out, comp = _run("RobotCellExport", {"BasePlane": plane, "Track": True, "Obstacles": [box, mesh, tri],
                                         "File": str(tmp_path / "cell.json"), "Write": True})
    assert comp.messages == [] and barcli_main(["validate", out["Path"]]) == 0
    data = json.loads(Path(out["Path"]).read_text())["data"]
    assert data["obstacles"][0]["frame"]["data"]["point"] == pytest.approx([1.8675, -2.8275, -0.098])
    assert data["obstacles"][0]["size"] == pytest.approx([2.439, 4.385, 0.204])
    assert data["obstacles"][1]["size"] == [1.0, 2.0, 3.0] and data["track"]["stroke"] == [0.0, 3.6]
    assert data["obstacles"][2]["kind"] == "mesh" and data["obstacles"][2]["path"] == "cell_meshes/obstacle_2.obj"
    assert (tmp_path / "cell_meshes" / "obstacle_2.obj").read_text().splitlines()[-1] == "f 1 2 3"
    assert out["Info"].endswith("2 box and 1 mesh obstacles, written to " + out["Path"])
    out, comp = _run("RobotCellExport", {"Tool": "welder"})
    assert comp.messages[0][0] == "error" and "tool must be" in comp.messages[0][1]


def test_plan_import_component(rhino, tmp_path):
    from test_gh_bridge import _hand_plan  # the same hand-made plan as the logic tests

    from gh_bridge.envelopes import write_json
    from gh_bridge.network import export_bar_network

    lines = [((0, 0, 0), (1, 0, 0)), ((0, 0, 0.02), (0, 1, 0.02)), ((1, 0, 0.02), (1, 1, 0.02))]
    write_json(str(tmp_path / "design.json"), export_bar_network(lines, 0.01, grounded=[True, False, False]))
    (tmp_path / "plan.json").write_text(dumps_document(_hand_plan()))
    out, comp = _run("PlanImport", {"File": str(tmp_path / "plan.json"), "Step": 1, "Time": 2.0, "Watch": True})
    assert out["Order"] == [2, 0, 1] and out["Built"] == [2, 0]
    assert [(b.From.X, b.To.Y) for b in out["Bars"]] == [(1.0, 1.0), (0.0, 0.0)]
    assert out["Colours"] == [(68, 1, 84), (33, 145, 140)]
    assert out["JointNames"] == ["track", "j1"] and out["JointValues"] == pytest.approx([0.5, 1.5])
    assert out["TotalTime"] == pytest.approx(6.5) and out["Deformation"] == [1e-4, 2.5e-4, 3e-4]
    assert out["FitUpGap"] == [0.0, 1.5e-4, None] and out["Info"].endswith("fit-up gap at step 2: 0.150 mm")
    assert len(out["TCPPaths"]) == 1 and len(out["TCPPaths"][0]) == 3
    assert comp.scheduled == [1000] and all(level == "remark" for level, _ in comp.messages)
    # a compas_fab-like robot gets a Configuration with the plan's values by joint name

    class Cfg:
        def __init__(self, values, types_, names):
            self.joint_values, self.joint_types, self.joint_names = values, types_, names

    robot = types.SimpleNamespace(zero_configuration=lambda: Cfg([0.0, 0.0, 0.0], [2, 0, 0], ["track", "j1", "j2"]))
    out, _ = _run("PlanImport", {"File": str(tmp_path / "plan.json"), "Time": 6.25, "Robot": robot})
    assert out["Configuration"].joint_values == pytest.approx([0.75, 1.0, 0.0])
    rhino.doc.ModelUnitSystem = 2  # a millimetre document: bars and paths drawn in mm
    out, _ = _run("PlanImport", {"File": str(tmp_path / "plan.json"), "Step": 0})
    assert [(b.From.X, b.To.Y, b.To.Z) for b in out["Bars"]] == [(1000.0, 1000.0, 20.0)]
    assert out["TCPPaths"][0][2].Y == pytest.approx(100.0) and out["Deformation"][0] == 1e-4  # still metres
    out, comp = _run("PlanImport", {"File": str(tmp_path / "missing.json")})
    assert comp.messages == [("warning", "no plan yet at " + str(tmp_path / "missing.json"))]
    # what barcli watch writes for a design that does not validate: a failed plan with the reason
    from barcli.model import FailureReport, Plan

    (tmp_path / "failed.json").write_text(dumps_document(Plan(status="failed", report=FailureReport(
        reason="design invalid: $.data.bars[3].axis: zero length"))))
    out, comp = _run("PlanImport", {"File": str(tmp_path / "failed.json"), "Design": str(tmp_path / "design.json")})
    assert out["Order"] == [] and out["Bars"] == [] and out["Info"].startswith("failed: 0 of 0")
    assert ("warning", "no plan: design invalid: $.data.bars[3].axis: zero length") in comp.messages
    out, comp = _run("PlanImport", {"File": str(tmp_path / "design.json")})  # not a plan: one error line
    assert comp.messages[0][0] == "error" and "$.dtype: not a barcli Plan document" in comp.messages[0][1]


def test_plan_component_runs_in_the_background(rhino, tmp_path):
    """The Plan component starts a run on Run, polls it on re-solves, and reports the result."""
    script = tmp_path / "fake_barcli"
    script.write_text(f"#!{sys.executable}\nimport sys, time\nprint('planning', ' '.join(sys.argv[1:]), flush=True)\n"
                      "time.sleep(0.3)\nopen(sys.argv[sys.argv.index('-o') + 1], 'w').write('{}')\nprint('done')\n")
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    inputs = {"Design": str(tmp_path / "d.json"), "Cell": "c.json", "Output": str(tmp_path / "p.json"),
              "NoMotion": True, "Barcli": str(script), "Timeout": 30.0, "Run": True}
    comp = _Component()
    out, _ = _run("Plan", inputs, comp)
    assert out["Status"].startswith("running") and comp.scheduled == [500]
    deadline = time.monotonic() + 20
    while out["Status"].startswith("running") and time.monotonic() < deadline:
        time.sleep(0.05)
        out, _ = _run("Plan", inputs, comp)  # Run still True: no second run starts
    assert out["Done"] is True and out["PlanFile"] == inputs["Output"] and os.path.exists(inputs["Output"])
    assert out["Log"][0] == "planning plan {} --cell c.json -o {} --no-motion --progress".format(
        inputs["Design"], inputs["Output"]) and out["Log"][-1] == "done"
    out, comp2 = _run("Plan", dict(inputs, Run=False, Design=None), comp)
    assert out["Done"] is True  # the last result stays on the component until the next run


def test_batch_component_runs_barcli_batch_and_reads_the_summary(rhino, tmp_path):
    """The Batch component on a folder of two exported variants and their manifest: a real barcli batch
    on a one-worker local Dask cluster, summary.json read back one row per variant."""
    from barcli.examples import tet_chain_arch
    from barcli.model import load_document, save_document
    from gh_bridge.batch import write_manifest
    from gh_bridge.runner import python_barcli

    folder = tmp_path / "variants"
    designs = []
    for width in (0.11, 0.12):
        designs.append(str(folder / f"w{width}.json"))
        folder.mkdir(exist_ok=True)
        save_document(tet_chain_arch(n_tets=1, span=0.5, width=width, name=f"w{width}"), designs[-1])
    designs.append(str(folder / "broken.json"))
    Path(designs[-1]).write_text(dumps_document(tet_chain_arch(n_tets=4, span=0.9, width=0.12)))  # bars collide
    write_manifest(str(folder), designs, [{"width": 0.11}, {"width": 0.12}, {"width": 0.12, "n_tets": 4}])
    inputs = {"Variants": str(folder), "Cell": "abb_irb4600_40_255_track", "Output": "out", "Workers": 1,
              "NoMotion": True, "Barcli": python_barcli(), "Timeout": 300.0, "Run": True}
    comp = _Component()
    out, _ = _run("Batch", inputs, comp)
    assert out["Info"].startswith("running") and comp.scheduled == [1000]
    deadline = time.monotonic() + 240
    while out["Info"].startswith("running") and time.monotonic() < deadline:
        time.sleep(0.2)
        out, _ = _run("Batch", inputs, comp)
    assert out["Done"] is True, (out["Info"], out["Log"])
    assert out["Names"] == ["w0.11", "w0.12", "broken"] and out["Status"] == ["solved", "solved", "failed"]
    assert out["Reasons"][2].startswith("invalid design: $.data.bars[11].axis") and out["Plans"][2] is None
    assert out["Info"] == "3 variants: 1 failed, 2 solved"
    for plan_file, worst in zip(out["Plans"][:2], out["WorstDeformation"][:2]):
        plan = load_document(plan_file, "Plan")
        assert worst == pytest.approx(max(s.max_deformation for s in plan.steps) * 1e3)
    assert out["Rows"][1].parameters == {"width": 0.12} and os.path.isfile(out["Summary"])
    assert ("remark", out["Rows"][2].line()) in comp.messages


def test_batch_arguments_and_manifest(tmp_path):
    from gh_bridge.batch import batch_args, read_summary, write_manifest

    (tmp_path / "a.json").write_text("{}")
    assert batch_args(str(tmp_path), "out", cell="c.json", workers=2, no_motion=True) == [
        "batch", str(tmp_path), "-o", "out", "--cell", "c.json", "--workers", "2", "--no-motion", "--progress"]
    m = write_manifest(str(tmp_path), [str(tmp_path / "a.json")], [{"span": 1.5}], names=["a1"])
    assert json.loads(Path(m).read_text()) == {"version": 1, "variants": [
        {"design": "a.json", "name": "a1", "parameters": {"span": 1.5}}]}
    assert batch_args(str(tmp_path), "out", scheduler="tcp://h:8786", resume=True, progress=False)[:3] == [
        "batch", "--manifest", m]
    with pytest.raises(ValueError, match="plain file name"):
        write_manifest(str(tmp_path), [str(tmp_path / "a.json")], names=["../x"])
    with pytest.raises(ValueError, match="no such folder"):
        batch_args(str(tmp_path / "nope"), "out")
    with pytest.raises(ValueError, match="no summary yet"):
        read_summary(str(tmp_path))
