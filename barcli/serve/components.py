"""The five Hops components barcli serves: their URIs, inputs and outputs, as Hops shows them."""

from __future__ import annotations

from .hops import ITEM, LIST, Component, Param

DESIGN = "BarNetwork JSON text (Bar Network Export's file content, or /barcli/network's Design)"
_WORKDIR = "; or a file path inside the server's --workdir"
CELL = "robot cell: a catalog name (barcli robots list, e.g. abb_irb4600_40_255_track) or RobotCell JSON"


def components() -> list[Component]:
    """The components, in the order ``GET /`` lists them."""
    T, N, I, B = "text", "number", "integer", "boolean"
    return [
        Component(
            "/barcli/validate", "barcli validate",
            "Check a design (and a robot cell) against barcli's schema and rules: every finding with its JSON path.",
            [Param("Design", T, DESIGN + _WORKDIR),
             Param("Cell", T, CELL + _WORKDIR + " (optional)", optional=True)],
            [Param("Valid", B, "true when there is no error"),
             Param("Errors", T, "one line per error: JSON path: what to fix", LIST),
             Param("Warnings", T, "one line per warning", LIST)]),
        Component(
            "/barcli/network", "barcli network",
            "Bar axes + radii -> a barcli design (gh_bridge's Bar Network Export): joints where bars touch.",
            [Param("Bars", "line", "bar axes (lines)", LIST),
             Param("Radius", N, "bar radius in the drawing's units: one for all, or one per bar", LIST),
             Param("Grounded", B, "per bar: fixed to the ground (optional; or use GroundHeight)", LIST,
                   optional=True),
             Param("GroundHeight", N, "bars with an end at or below this z are grounded (optional)", optional=True),
             Param("Process", T, "assembly (default) or extrusion", optional=True, default="assembly"),
             Param("Units", T, "units of the lines and radii: m or mm (default: the Rhino document's, "
                               "which Hops sends)", optional=True)],
            [Param("Design", T, "the BarNetwork JSON document (feed it to validate, analyze, plan)"),
             Param("Joints", "line", "one line per joint, between its two contact points", LIST)]),
        Component(
            "/barcli/analyze", "barcli analyze",
            "Self-weight deformation of the design or of a partial structure (linear-elastic 3D frame).",
            [Param("Design", T, DESIGN + _WORKDIR),
             Param("Elements", I, "bar ids of the partial structure (optional; default all bars)", LIST,
                   optional=True),
             Param("Scale", N, "exaggeration of the displaced bars (default 100)", optional=True, default=100.0)],
            [Param("MaxDeformation", N, "largest nodal translation, m (-1 when infeasible)"),
             Param("Node", I, "where it occurs: mesh node (assembly) or design node (extrusion)"),
             Param("Feasible", B, "false for floating parts or mechanisms"),
             Param("Reason", T, "why it is infeasible"),
             Param("Displaced", "line", "the bars at their deformed positions, displacements times Scale", LIST)]),
        Component(
            "/barcli/plan", "barcli plan",
            "Construction sequence and robot motions. A plan that takes longer than the server's --wait "
            "answers with Status 'running (job ...)': solve again with the same inputs to poll.",
            [Param("Design", T, DESIGN + _WORKDIR),
             Param("Cell", T, CELL + _WORKDIR),
             Param("Options", T, "barcli plan flags, e.g. --tolerance 0.002 --seed 3 --heuristic z "
                                 "--time-limit 60 --max-backtracks 1000 --process extrusion --reproducible "
                                 "(optional)", optional=True),
             Param("NoMotion", B, "true: sequence + stiffness + end-pose IK/collision only (fast)", optional=True,
                   default=False)],
            [Param("Plan", T, "the Plan JSON document (for plan_view, barcli check, barcli export)"),
             Param("Status", T, "solved | failed | interrupted, or running (job id, progress) while it plans"),
             Param("Sequence", I, "element ids in construction order", LIST),
             Param("Deformation", N, "max deformation of the partial structure after each step, m", LIST),
             Param("TcpPaths", "curve", "the TCP path of every Cartesian motion (polylines)", LIST),
             Param("Report", T, "the failure report (JSON) when no plan was found", ITEM)]),
        Component(
            "/barcli/plan_view", "barcli plan view",
            "What a plan shows: the bars built up to a step, in order, and the robot's joints at a time.",
            [Param("Plan", T, "Plan JSON text (/barcli/plan's Plan)" + _WORKDIR),
             Param("Step", I, "0-based step: the bars placed up to and including it (default: the last; -1: none)",
                   optional=True),
             Param("Time", N, "time on the plan's clock, s (default 0)", optional=True, default=0.0),
             Param("Design", T, "the design the plan was made for (gives the bars' geometry)" + _WORKDIR
                   + " (optional: default the design the plan names, a file in --workdir or one this server "
                     "planned, checked by content hash)", optional=True)],
            [Param("Built", "line", "bar axes placed up to Step, in construction order", LIST),
             Param("Order", I, "their element ids, same order", LIST),
             Param("JointNames", T, "robot joint names", LIST),
             Param("JointValues", N, "joint values at Time (rad, m), in JointNames order", LIST),
             Param("TotalTime", N, "duration of the whole plan, s")]),
    ]


# inputs that hold documents: (component, input) -> document kind; a Cell may also be a catalog name
DOCUMENT_INPUTS = {"Design": "BarNetwork", "Cell": "RobotCell", "Plan": "Plan"}

__all__ = ["DOCUMENT_INPUTS", "components"]
