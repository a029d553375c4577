"""Plan Import: a barcli plan -> construction order, partial structure at a step, colours,
deformation, fit-up gap per step, TCP paths and the robot's joint values at a time (for compas_fab / Robots).

With Watch on, the file is polled every second and re-read only when it changed (barcli watch
rewrites it atomically), so feasibility shows while the design is edited.
"""
import os
import sys

_extra = os.environ.get("BARCLI_GH_BRIDGE")  # folder holding gh_bridge/, see gh_bridge/README.md
if _extra and _extra not in sys.path:
    sys.path.insert(0, _extra)

import scriptcontext as sc
import Grasshopper
import Rhino
import Rhino.Geometry as rg
from System.Drawing import Color
from Grasshopper.Kernel import GH_RuntimeMessageLevel as RML

from gh_bridge.plan_view import PlanCache

component = ghenv.Component
cache = sc.sticky.setdefault("barcli.plan_import." + str(component.InstanceGuid), PlanCache())


def _doc_units():
    us = Rhino.RhinoDoc.ActiveDoc.ModelUnitSystem
    return {Rhino.UnitSystem.Meters: "m", Rhino.UnitSystem.Millimeters: "mm"}.get(us)


def _pt(p):
    return rg.Point3d(p[0] * scale, p[1] * scale, p[2] * scale)


def _line(seg):
    return rg.Line(_pt(seg[0]), _pt(seg[1]))


Order = []
Built = []
Bars = []
Colours = []
Current = None
Deformation = []
FitUpGap = []
TCPPaths = []
JointNames = []
JointValues = []
Configuration = None
TotalTime = 0.0
Info = ""
try:
    units = Units or _doc_units() or "m"
    if units not in ("m", "mm"):
        raise ValueError("Units must be m or mm, got {!r}".format(units))
    scale = 1000.0 if units == "mm" else 1.0  # the plan is in metres; draw in the document's units
    if Watch:
        doc = component.OnPingDocument()
        if doc is not None:
            doc.ScheduleSolution(1000, Grasshopper.Kernel.GH_Document.GH_ScheduleDelegate(
                lambda d: component.ExpireSolution(False)))
    if not File:
        component.AddRuntimeMessage(RML.Warning, "give the plan File")
    elif not os.path.isfile(File):
        component.AddRuntimeMessage(RML.Warning, "no plan yet at " + File)
    else:
        view = cache.get(File, Design or None)
        Order = list(view.sequence)
        k = len(Order) - 1 if Step is None else max(-1, min(int(Step), len(Order) - 1))
        Built = view.built_after_step(k)
        Bars = [_line(view.bar_lines[e]) for e in Built if e in view.bar_lines]
        Colours = [Color.FromArgb(*view.colour(e)) for e in Built if e in view.bar_lines]
        if k >= 0 and view.element_of_step(k) in view.bar_lines:
            Current = _line(view.bar_lines[view.element_of_step(k)])
        Deformation = view.deformations()
        FitUpGap = view.fit_up_gaps()
        TCPPaths = [rg.Polyline([_pt(p) for p in pts]) for _, _, _, pts in view.tcp_paths]
        TotalTime = view.total_time
        t = Time if Time is not None else (view.step_time(k)[1] if k >= 0 and view.segments else 0.0)
        JointNames, JointValues = view.configuration_at(t)
        if Robot is not None and JointNames:
            zero = Robot.zero_configuration()
            by_name = dict(zip(JointNames, JointValues))
            values = [by_name.get(n, v) for n, v in zip(zero.joint_names, zero.joint_values)]
            Configuration = type(zero)(values, zero.joint_types, zero.joint_names)
        Info = "{}: {} of {} elements placed, {:.1f} s of motion".format(view.status, len(Built), len(Order),
                                                                         view.total_time)
        if k >= 0 and FitUpGap and FitUpGap[k] is not None:
            Info += ", fit-up gap at step {}: {:.3f} mm".format(k + 1, FitUpGap[k] * 1000.0)
        if view.failure_reason:
            component.AddRuntimeMessage(RML.Warning, "no plan: " + view.failure_reason)
        for note in view.notes:
            component.AddRuntimeMessage(RML.Remark, note)
except Exception as e:
    component.AddRuntimeMessage(RML.Error, str(e))
    Info = str(e)
