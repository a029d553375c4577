"""Processes are plug-ins: templates, skeleton, tool kind and a candidate generator, registered from one module.

The toy process below ("place only": transit + place, no pick) is declared in this file alone and
planned end to end (sequence search, element plans, transit) on a small design with real IK,
collision and FEA; nothing else in barcli knows of it.
"""

from __future__ import annotations

import numpy as np
import pytest

from barcli.fea import StructuralModel
from barcli.model import PlanRequest
from barcli.model.names import PROCESS_NAMES
from barcli.model.network import Support
from barcli.motion import (PROCESSES, TEMPLATES, ActionTemplate, Candidate, MotionPlanner, Phase, Process, Scene,
                           register_process)
from barcli.motion.processes.assembly import PLACE, place_candidates
from barcli.robot import load_cell
from barcli.search.planner import find_construction

from test_motion_primitives import _bars_network


def test_built_in_processes():
    assert PROCESSES["assembly"].skeleton == ("transit", "pick", "transfer", "place")
    assert PROCESSES["extrusion"].skeleton == ("transit", "extrude")
    assert PROCESSES["assembly"].primitives == ["pick", "place"] and PROCESSES["extrusion"].primitives == ["extrude"]
    assert PROCESSES["assembly"].tool_kind == "gripper" and PROCESSES["extrusion"].tool_kind == "extruder"
    # transit/transfer are planned after the primitives they join; transfer holds the element
    assert TEMPLATES["transit"].connection and not TEMPLATES["transit"].holding
    assert TEMPLATES["transfer"].connection and TEMPLATES["transfer"].holding
    assert not TEMPLATES["place"].connection and TEMPLATES["place"].holding
    # properties export reads: straight lines at the request's speed caps, free connections
    assert TEMPLATES["extrude"].phase("extrude").speed_cap == "extrusion_speed"
    assert TEMPLATES["place"].phase("approach").path == "linear" and TEMPLATES["transit"].phase(None).path == "free"
    assert TEMPLATES["place"].phase("retreat").may_touch == ("element at release",)



def test_built_in_traits_are_what_the_processes_declare():
    """The layers below motion (validate, fea callers) read a process's declarations as plain data
    (``barcli.model.names``); the built-in entries, there before motion is imported, are the declared ones."""
    from barcli.model.names import BUILTIN_TRAITS, process_traits, tool_traits

    for name, traits in BUILTIN_TRAITS.items():
        assert PROCESSES[name].traits == traits == process_traits(name)
    assert PROCESSES["extrusion"].nozzle and PROCESSES["extrusion"].from_node and not PROCESSES["extrusion"].jaws
    assert PROCESSES["assembly"].jaws and not (PROCESSES["assembly"].nozzle or PROCESSES["assembly"].from_node)
    assert tool_traits("gripper").jaws and tool_traits("extruder").nozzle and not tool_traits("suction").jaws
    assert process_traits(None) == process_traits("welding") == process_traits("")


def test_a_skeleton_must_name_registered_templates():
    with pytest.raises(ValueError, match="unregistered templates: glue"):
        register_process(Process("gluing", ("transit", "glue"), "gripper", lambda *a: iter(())))
    assert "gluing" not in PROCESSES


def test_document_names_are_the_registered_ones():
    """Process, tool kind and heuristic names in documents are checked against the registries, with the
    same message a closed list gives; registering a plug-in is what makes its name valid."""
    from pydantic import ValidationError

    from barcli.model import Tool
    from barcli.model.names import HEURISTIC_NAMES, TOOL_KINDS
    from barcli.search.heuristics import HEURISTICS, register_heuristic

    tcp = {"point": [0, 0, 0.1], "xaxis": [1, 0, 0], "yaxis": [0, 1, 0]}
    with pytest.raises(ValidationError, match=r"Input should be 'assembly' or 'extrusion'"):
        PlanRequest(process="welding")
    with pytest.raises(ValidationError, match=r"Input should be 'stiffplan', 'z', 'random' or 'dijkstra'"):
        PlanRequest(heuristic="lowest_first")
    with pytest.raises(ValidationError, match=r"Input should be 'gripper' or 'extruder'"):
        Tool(kind="welder", tcp_frame=tcp)
    try:
        register_process(Process("welding", ("transit",), "welder", lambda *a: iter(())))
        register_heuristic("lowest_first", lambda ctx: lambda e, state: float(e))
        req = PlanRequest.model_validate({"process": "welding", "heuristic": "lowest_first"})
        assert (req.process, req.heuristic) == ("welding", "lowest_first")
        assert Tool(kind="welder", tcp_frame=tcp).kind == "welder"
        with pytest.raises(ValidationError, match=r"'assembly', 'extrusion' or 'welding'"):
            PlanRequest(process="gluing")
    finally:
        PROCESSES.pop("welding", None)
        HEURISTICS.pop("lowest_first", None)
        PROCESS_NAMES.unregister("welding")
        TOOL_KINDS.unregister("welder")
        HEURISTIC_NAMES.unregister("lowest_first")
    with pytest.raises(ValidationError):
        PlanRequest(process="welding")


def place_only_candidates(ctx, element, built, full_motion, rejected, relabel=lambda m: m, what="place"):
    """Place only: the bar is already in the gripper at home; each grasp's place motions, best first
    (each motion passed through ``relabel``: a toy process may rename templates and phases)."""
    tally = []
    for g in ctx.samplers.grasps(element)[:16]:
        places = place_candidates(ctx, element, built, g, full_motion, rejected)
        while True:
            try:
                motions = next(places)
            except StopIteration as stop:
                tally.append(stop.value)
                break
            yield Candidate([relabel(m) for m in motions], grasp=g,
                            parameters={"grasp_index": g.index, "choice": motions[0].parameters["choice"]})
    return f"no {what} with any of {len(tally)} grasps" + (f": {tally[0]}" if tally else "")


@pytest.fixture
def place_only():
    lay = ActionTemplate("lay", holding=True, tool_on=True, parameters=("grasp",), phases=PLACE.phases)
    proc = register_process(Process("place_only", ("transit", "place"), "gripper", place_only_candidates,
                                    templates=(lay,)))
    yield proc
    PROCESSES.pop("place_only")
    TEMPLATES.pop("lay")
    PROCESS_NAMES.unregister("place_only")


def test_a_toy_process_plans_a_small_design(place_only):
    # three bars: two sleepers on the table, one across them (as in test_motion_primitives)
    R = 0.013
    bars = [((1.25, -1.65, 0.05), (1.25, -1.35, 0.05), None), ((1.45, -1.65, 0.05), (1.45, -1.35, 0.05), None),
            ((1.10, -1.50, 0.05 + 2 * R), (1.60, -1.50, 0.05 + 2 * R), None)]
    joints = [((0, 2), (1.25, -1.5, 0.05), (1.25, -1.5, 0.05 + 2 * R)),
              ((1, 2), (1.45, -1.5, 0.05), (1.45, -1.5, 0.05 + 2 * R))]
    net = _bars_network(bars, joints)
    net = net.model_copy(update={"supports": [Support(bar=0, point=(1.25, -1.6, 0.05)),
                                              Support(bar=1, point=(1.45, -1.6, 0.05))]})
    cell = load_cell("abb_irb4600_40_255_track")
    # a registered process is a name a plan request may use
    req = PlanRequest(process="place_only", heuristic="z", tolerance=0.01)
    with MotionPlanner(cell, net, req, seed=0) as mp:
        c = find_construction(net, req, StructuralModel.from_network(net), mp)
        assert c.outcome.found, mp.failure_reason(2)
        seq = c.outcome.sequence
        assert seq.index(2) == 2  # the cross bar rests on the sleepers: it goes last
        q = mp.home
        for k, (e, acts) in enumerate(zip(seq, c.actions_per_step)):
            names = [a.template for a in acts]
            assert names[0] == "transit" and "pick" not in names and "transfer" not in names
            assert [a.parameters["phase"] for a in acts if a.template == "place"] == ["approach", "insert", "retreat"]
            for a in acts:  # continuous from home back to home, every action free at double resolution
                pts = [np.array(p.joint_values) for p in a.trajectory.points]
                assert np.allclose(pts[0], q, atol=1e-9)
                q = pts[-1]
                built = frozenset(seq[:k]) if not a.parameters.get("to_home") else frozenset(seq)
                if a.template == "transit":
                    for qa, qb in zip(pts[:-1], pts[1:]):
                        assert mp.segment_free(qa, qb, Scene(built), mp.resolution / 2, mp.angle_step / 2)
                # the declared tool signal of each phase is what was planned
                assert a.tool_on == TEMPLATES[a.template].phase(a.parameters.get("phase")).tool_on
        assert np.allclose(q, mp.home)
        # FK: the end of each place insertion holds the bar at its final pose
        for e, ep in c.outcome.element_plans.items():
            approach = next(m for m in ep.motions if m.phase == "insert")
            T_bar = mp.kin.fk(approach.end) @ ep.grasp_T
            assert np.allclose(T_bar[:3, 3], net.bar(e).axis.midpoint, atol=1e-7)


def test_declared_tool_signals_match_planned_actions():
    from test_motion_primitives import assembly_scene, extrusion_scene

    for cell, net, req, built, e in (
            ("abb_irb4600_40_255_track", assembly_scene(), PlanRequest(process="assembly"), {0, 1}, 2),
            ("abb_irb120_3_58/extruder", extrusion_scene(),
             PlanRequest(process="extrusion", approach_distance=0.02, retreat_distance=0.02), set(), 0)):
        with MotionPlanner(load_cell(cell), net, req) as mp:
            ep = mp.plan_element(e, frozenset(built))
            assert ep is not None
            for a in ep.actions:
                assert a.tool_on == TEMPLATES[a.template].phase(a.parameters["phase"]).tool_on, a.parameters


# ------------------------------------------------------------------ a plug-in through the whole CLI

def lay_candidates(ctx, element, built, full_motion, rejected):
    """Suction lay: the bar is on the suction cup at home; it is lowered towards its final pose
    ("descend"), seated in its last insertion_length ("seat"), and the cup lets go and lifts off
    ("lift"): the assembly place motions (same geometry, same collision rules) under the toy's own
    template and phase names."""
    from dataclasses import replace

    renamed = {"approach": "descend", "insert": "seat", "retreat": "lift"}
    return (yield from place_only_candidates(ctx, element, built, full_motion, rejected, what="lay",
                                             relabel=lambda m: replace(m, template="lay", phase=renamed[m.phase])))


@pytest.fixture
def suction_lay():
    """A process declared here alone: its own template ("lay"), phases ("descend", "lift"), tool kind
    ("suction") and a heuristic ("highest_first"), registered for the test and removed after it."""
    from barcli.model.names import HEURISTIC_NAMES, TOOL_KINDS
    from barcli.search.heuristics import HEURISTICS, register_heuristic

    lay = ActionTemplate("lay", holding=True, tool_on=True, parameters=("grasp",), phases=(
        Phase("descend", tool_on=True),
        Phase("seat", tool_on=True, may_touch=("joined bars",), builds=True, contact="insert"),
        Phase("lift", tool_on=False, may_touch=("element at release",), first_contact="release")))
    proc = register_process(Process("suction_lay", ("transit", "lay"), "suction", lay_candidates, templates=(lay,)))
    # built last: the highest elements first removed, from the design alone (the z heuristic's rule)
    register_heuristic("highest_first", lambda ctx: lambda e, state: -float(ctx.network.bar(e).axis.midpoint[2]))
    yield proc
    PROCESSES.pop("suction_lay")
    TEMPLATES.pop("lay", None)
    HEURISTICS.pop("highest_first")
    PROCESS_NAMES.unregister("suction_lay")
    TOOL_KINDS.unregister("suction")
    HEURISTIC_NAMES.unregister("highest_first")


def test_a_plug_in_process_plans_exports_and_checks_through_the_cli(suction_lay, tmp_path, capsys):
    """The plug-in above goes through ``barcli plan``, ``export rapid`` and ``check`` (in this process,
    where it is registered) like a built-in: the CLI lists and accepts its names, timing caps its linear
    phases at the TCP speed, RAPID blends them with the linear zone and switches its tool, the checker
    passes the plan; and the export reads the declarations: without them the plan is refused."""
    import json
    import shutil

    from barcli.cli.main import main
    from barcli.export.rapid_parse import compare_with_plan, read_program
    from barcli.model import save_document
    from barcli.robot import RobotKinematics, find_cell

    R = 0.013
    bars = [((1.25, -1.65, 0.05), (1.25, -1.35, 0.05), None), ((1.45, -1.65, 0.05), (1.45, -1.35, 0.05), None),
            ((1.10, -1.50, 0.05 + 2 * R), (1.60, -1.50, 0.05 + 2 * R), None)]
    joints = [((0, 2), (1.25, -1.5, 0.05), (1.25, -1.5, 0.05 + 2 * R)),
              ((1, 2), (1.45, -1.5, 0.05), (1.45, -1.5, 0.05 + 2 * R))]
    net = _bars_network(bars, joints, process="suction_lay")  # a registered process is a valid design process
    net = net.model_copy(update={"supports": [Support(bar=0, point=(1.25, -1.6, 0.05)),
                                              Support(bar=1, point=(1.45, -1.6, 0.05))]})
    # the paper's cell with a suction cup (a tool kind only the plug-in names) instead of the gripper
    catalog = find_cell("abb_irb4600_40_255_track")
    doc = json.loads(catalog.read_text())
    doc["data"].update(name="suction_cell")
    doc["data"]["tool"].update(kind="suction", name="cup", signal_on="")
    for f in ("robot.urdf", "robot.srdf"):
        shutil.copy(catalog.parent / f, tmp_path / f)
    design, cell_file, plan_file = tmp_path / "lay.json", tmp_path / "cell.json", tmp_path / "lay.plan.json"
    cell_file.write_text(json.dumps(doc))
    cell = load_cell(cell_file)
    save_document(net, design)

    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    usage = capsys.readouterr().out
    assert "suction_lay" in usage and "highest_first" in usage  # --process/--heuristic list the registries
    # the gripper cell cannot do it: the process declares a suction tool
    assert main(["plan", str(design), "--cell", "abb_irb4600_40_255_track", "-o", str(plan_file), "--quiet"]) != 0
    err = capsys.readouterr().err
    assert "is suction_lay but cell" in err and "has a gripper" in err and not plan_file.exists(), err
    assert main(["plan", str(design), "--cell", str(cell_file), "-o", str(plan_file), "--process", "suction_lay",
                 "--heuristic", "highest_first", "--tolerance", "0.01", "--reproducible", "--quiet"]) == 0
    plan = json.loads(plan_file.read_text())["data"]
    assert plan["process"] == "suction_lay" and plan["sequence"][-1] == 2  # the cross bar rests on the others
    kin = RobotKinematics.from_cell(cell)
    linear_speed = PlanRequest().linear_speed
    for step in plan["steps"]:
        acts = step["actions"]
        assert {a["template"] for a in acts} == {"transit", "lay"}
        assert [a["parameters"]["phase"] for a in acts if a["template"] == "lay"] == ["descend", "seat", "lift"]
        for a in acts:
            declared = TEMPLATES[a["template"]].phase(a["parameters"].get("phase"))
            assert a["tool_on"] == declared.tool_on
            assert (a.get("tcp_path") is not None) == (declared.path == "linear")
            if declared.path == "linear":  # capped at the request's linear speed, by our own FK
                q = np.array([p["joint_values"] for p in a["trajectory"]["points"]])
                t = np.array([p["time_from_start"]["secs"] + 1e-9 * p["time_from_start"]["nsecs"]
                              for p in a["trajectory"]["points"]])
                order = [a["trajectory"]["joint_names"].index(n) for n in kin.joint_names]
                tcp = kin.fk(q[:, order])[:, :3, 3]
                speed = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / np.diff(t)
                assert 0.5 * linear_speed < speed.max() <= linear_speed * (1 + 1e-3)

    rapid = tmp_path / "rapid"
    # a plug-in tool kind has no default signal: a clear error, nothing written
    assert main(["export", "rapid", str(plan_file), "--cell", str(cell_file), "-o", str(rapid)]) != 0
    assert "tool kind 'suction' has no default RAPID signal" in capsys.readouterr().err
    assert not rapid.exists() or not any(rapid.iterdir())
    assert main(["export", "rapid", str(plan_file), "--cell", str(cell_file), "-o", str(rapid),
                 "--signal", "doSuction", "--dwell", "2"]) == 0
    modules = read_program(rapid)
    from barcli.model import load_document
    assert compare_with_plan(modules, load_document(plan_file), "track").within()
    for mod in modules:
        lays = [a for a in mod.actions if a.template == "lay"]
        transits = [a for a in mod.actions if a.template == "transit" and len(a.zones) > 1]
        assert len(lays) == 3 and transits
        # zones[0] is where the action starts (the previous one's end), the last one stops ("fine")
        assert all(set(a.zones[1:-1]) == {"z1"} and a.zones[-1] == "fine" for a in lays)  # linear phases
        assert all(set(a.zones[1:-1]) == {"z10"} for a in transits)  # free phases
        # the cup lets go of the held bar after the glue dwell, at the start of the lift
        assert lays[2].waits == [2.0] and lays[2].signals == [("doSuction", 0)]

    capsys.readouterr()
    assert main(["check", str(plan_file), "--design", str(design), "--cell", str(cell_file), "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["sound"] and report["configurations_checked"] > 100 and report["structures_analysed"] == 3
    # the export reads the declarations: without the template the plan is refused, naming it
    TEMPLATES.pop("lay")
    assert main(["check", str(plan_file), "--design", str(design), "--cell", str(cell_file)]) != 0
    assert "action template 'lay' is not declared by any registered process" in capsys.readouterr().err
