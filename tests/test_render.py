"""barcli render: the structure coloured by construction order with step numbers, and the
deformation history; checked on the figure's artists and on the PNG's pixels."""

from __future__ import annotations

import sys as _sys
from pathlib import Path as _Path

# gh_bridge is not an installed package (it goes to Rhino, not to site-packages): import it from the checkout
_sys.path.insert(0, str(_Path(__file__).resolve().parents[1]))

import json
from pathlib import Path

import numpy as np
import pytest

from barcli.cli.main import main as barcli_main
from barcli.export.render import deformation_history, load_plan_and_design, render_figure, render_png
from barcli.model import Plan, Step, dumps_document, parse_document, save_document

VIRIDIS_START, VIRIDIS_END = (68, 1, 84), (253, 231, 37)
LINES = [((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)), ((0.0, 0.0, 0.02), (0.0, 1.0, 0.02)), ((1.0, 0.0, 0.02), (1.0, 1.0, 0.02)),
         ((0.0, 1.0, 0.04), (1.0, 1.0, 0.04))]


def _design(tmp_path: Path) -> Path:
    from gh_bridge.envelopes import write_json
    from gh_bridge.network import export_bar_network

    return Path(write_json(str(tmp_path / "design.json"),
                           export_bar_network(LINES, 0.01, grounded=[True, False, False, False], name="frame")))


def _plan(sequence=(2, 0, 1, 3), deformations=(1e-4, 2.5e-4, 3e-4, 2e-4), status="solved") -> Plan:
    return Plan(status=status, design="design.json", tolerance=5e-4, sequence=list(sequence),
                steps=[Step(index=k, element=e, max_deformation=d) for k, (e, d) in enumerate(zip(sequence, deformations))])


def _labels(fig) -> dict:
    """The step numbers of the structure panel, after drawing the figure as the PNG is drawn (Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return {t.get_gid(): t for t in fig.axes[0].texts if (t.get_gid() or "").startswith("step-")}


def _distance_to_bar(ax3, xy_axes, line) -> float:
    """Pixels from a point given in axes fractions to the drawn (projected) bar axis."""
    from mpl_toolkits.mplot3d import proj3d

    p = ax3.transAxes.transform(xy_axes)
    a, b = (np.asarray(ax3.transData.transform(proj3d.proj_transform(*q, ax3.M)[:2])) for q in line)
    u = np.clip(np.dot(p - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + u * (b - a))))


def test_figure_colours_numbers_and_history(tmp_path):
    import matplotlib

    _, net = parse_document(json.loads(_design(tmp_path).read_text()))
    plan = _plan()
    fig = render_figure(plan, net)
    ax3, ax2 = fig.axes[0], fig.axes[1]
    bars = [c for c in ax3.collections if c.get_gid() == "bars"][0]
    cmap = matplotlib.colormaps["viridis"]
    assert np.allclose(bars.get_colors(), [cmap(k / 3) for k in range(4)])  # in build order
    segs = bars._segments3d  # the 3D segments as given, in build order 2, 0, 1, 3
    assert np.allclose(np.asarray(segs), np.asarray([LINES[e] for e in plan.sequence]))
    labels = _labels(fig)
    assert sorted(labels) == ["step-1", "step-2", "step-3", "step-4"]
    for k, e in enumerate(plan.sequence):  # step k+1 is written on (or led to) its bar
        t = labels[f"step-{k + 1}"]
        assert t.get_text() == str(k + 1)
        assert _distance_to_bar(ax3, t.xy, LINES[e]) < 1.0  # px
    assert ax2.get_xlabel() == "elements built"
    assert all(float(x).is_integer() for x in ax2.get_xticks())
    line = [ln for ln in ax2.lines if ln.get_gid() == "deformation"][0]
    assert np.allclose(line.get_xdata(), [1, 2, 3, 4]) and np.allclose(line.get_ydata(), [0.1, 0.25, 0.3, 0.2])
    tol = [ln for ln in ax2.lines if ln.get_gid() == "tolerance"][0]
    assert np.allclose(tol.get_ydata(), [0.5, 0.5])


def test_partial_plan_draws_unplaced_bars_and_gaps(tmp_path):
    _, net = parse_document(json.loads(_design(tmp_path).read_text()))
    plan = Plan(status="partial", sequence=[3, 1], steps=[Step(index=0, element=3, max_deformation=1e-4),
                                                          Step(index=1, element=1)])
    steps, d = deformation_history(plan)
    assert list(steps) == [1, 2] and d[0] == 1e-4 and np.isnan(d[1])
    fig = render_figure(plan, net)
    dashed = [c for c in fig.axes[0].collections if c.get_label() == "not placed"]
    assert len(dashed) == 1 and len(dashed[0]._segments3d) == 2
    from barcli.model import FailureReport

    failed = Plan(status="failed", report=FailureReport(reason="bar 2 never had a feasible place"))
    fig = render_figure(failed, net)
    assert fig._suptitle.get_text() == ("frame: failed, PARTIAL: the last 0 of 4 elements (deepest partial "
                                        "sequence)\nbar 2 never had a feasible place")
    assert len([c for c in fig.axes[0].collections if c.get_label().startswith("not sequenced")][0]._segments3d) == 4


def test_failed_plan_shows_its_deepest_sequence_in_build_order(tmp_path):
    """The report's deepest sequence (the backward search's removals, reversed) numbered 1.. in build
    order, called partial, the other bars dashed as not sequenced."""
    import matplotlib

    from barcli.model import FailureReport

    _, net = parse_document(json.loads(_design(tmp_path).read_text()))
    failed = Plan(status="interrupted", sequence=[], report=FailureReport(reason="interrupted by the user",
                                                                           deepest_sequence=[3, 1]))
    fig = render_figure(failed, net)
    ax3 = fig.axes[0]
    bars = [c for c in ax3.collections if c.get_gid() == "bars"][0]
    assert np.allclose(np.asarray(bars._segments3d), np.asarray([LINES[3], LINES[1]]))
    cmap = matplotlib.colormaps["viridis"]
    assert np.allclose(bars.get_colors(), [cmap(0.0), cmap(1.0)])
    labels = _labels(fig)
    assert _distance_to_bar(ax3, labels["step-1"].xy, LINES[3]) < 1.0 and sorted(labels) == ["step-1", "step-2"]
    assert "PARTIAL: the last 2 of 4 elements" in fig._suptitle.get_text()
    assert "partial sequence in build order" in ax3.get_title()
    dashed = [c for c in ax3.collections if c.get_label() == "not sequenced yet (built before step 1)"]
    assert len(dashed) == 1 and len(dashed[0]._segments3d) == 2
    assert [t.get_text() for t in ax3.get_legend().get_texts()] == ["not sequenced yet (built before step 1)",
                                                                     "partial sequence, build order"]


def test_deepest_sequence_of_a_real_search_is_a_build_order(repo_root):
    """Checked by the FEA, not by the search: on top of the elements the search did not sequence,
    building the deepest sequence in its order keeps every partial structure within the tolerance
    (and building it in the reverse order does not)."""
    from barcli import api
    from barcli.fea import StructuralModel

    design = api.load_design(repo_root / "examples" / "tet_arch.json")
    tol = 6e-5  # tight enough that no order of the whole arch passes, loose enough for a long partial one
    plan = api.plan(design, "abb_irb4600_40_255_track", {"motion": False, "tolerance": tol, "max_backtracks": 30})
    seq = plan.report.deepest_sequence
    assert plan.status == "failed" and len(seq) >= 5
    rest = [b for b in design.bar_ids if b not in seq]
    model = StructuralModel.from_network(design)

    def worst(order):
        res = [model.analyze(rest + order[:k]) for k in range(1, len(order) + 1)]
        return max(r.max_displacement if r.feasible else np.inf for r in res)

    assert worst(seq) <= tol < worst(seq[::-1])


def test_example_step_numbers_do_not_overlap(repo_root):
    """Every step of the example arch is numbered, each number on its bar or led to it, no two overlap."""
    from barcli import api

    design = api.load_design(repo_root / "examples" / "tet_arch.json")
    seq = [3, 0, 1, 2, 4, 5, 6, 8, 7, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
    plan = Plan(design="tet_arch.json", tolerance=5e-3, sequence=seq,
                steps=[Step(index=k, element=e, max_deformation=1e-4 * (k + 1)) for k, e in enumerate(seq)])
    for p in (plan, api.plan(design, "abb_irb4600_40_255_track", {"motion": False})):
        fig = render_figure(p, design)
        labels = _labels(fig)
        assert sorted(labels, key=lambda g: int(g[5:])) == [f"step-{k + 1}" for k in range(21)]
        renderer = fig.canvas.get_renderer()
        boxes = {g: t.get_bbox_patch().get_window_extent(renderer) for g, t in labels.items()}  # text + its box
        names = sorted(boxes)
        for i, g in enumerate(names):
            assert not [h for h in names[i + 1:] if boxes[g].overlaps(boxes[h])], g
        ax3 = fig.axes[0]
        for g, t in labels.items():  # a leader line from a moved number to its bar crosses no other number
            a, b = ax3.transAxes.transform(t.xyann), ax3.transAxes.transform(t.xy)
            pts = a + np.linspace(0.0, 1.0, 200)[:, None] * (b - a)
            for h in names:
                if h != g:
                    x0, y0, x1, y1 = boxes[h].extents
                    assert not np.any((pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)), (g, h)
        axis = {b.id: (b.axis.start, b.axis.end) for b in design.bars}
        for k, e in enumerate(p.sequence):
            assert _distance_to_bar(fig.axes[0], labels[f"step-{k + 1}"].xy, axis[e]) < 1.0


def _pixels_near(img: np.ndarray, rgb, tol: float = 12.0) -> int:
    return int((np.linalg.norm(img[..., :3] * 255.0 - np.asarray(rgb), axis=-1) < tol).sum())


def test_cli_writes_the_png_beside_the_plan(tmp_path):
    import matplotlib.image as mpimg

    _design(tmp_path)
    plan_path = tmp_path / "plan.json"
    save_document(_plan(), plan_path)
    out = tmp_path / "sequence.png"
    assert barcli_main(["render", str(plan_path), "-o", str(out), "--dpi", "60"]) == 0
    img = mpimg.imread(out)
    assert img.shape[:2] == (round(5.6 * 60), 12 * 60)
    # the first bar (viridis start) and the last (viridis end) are drawn in their colours
    assert _pixels_near(img, VIRIDIS_START) > 30 and _pixels_near(img, VIRIDIS_END) > 30
    first = out.read_bytes()
    assert barcli_main(["render", str(plan_path), "-o", str(out), "--dpi", "60"]) == 0
    assert out.read_bytes() == first, "same plan, same picture, byte for byte"


def test_cli_errors_are_one_line_and_write_nothing(tmp_path, capsys):
    plan_path = tmp_path / "plan.json"
    save_document(_plan(), plan_path)
    out = tmp_path / "x.png"
    assert barcli_main(["render", str(plan_path), "-o", str(out)]) == 2  # design.json is not there
    err = capsys.readouterr().err
    assert "$.data.design" in err and "--design" in err and not out.exists()
    design = _design(tmp_path)
    bad = tmp_path / "bad_plan.json"
    save_document(_plan(sequence=(0, 1, 7, 2)), bad)
    assert barcli_main(["render", str(bad), "--design", str(design), "-o", str(out)]) == 2
    assert "$.data.sequence[2]: element 7 is not a bar of the design" in capsys.readouterr().err
    assert not out.exists()
    with pytest.raises(Exception, match="dpi must be within"):
        plan, net, _ = load_plan_and_design(plan_path, design)
        render_png(plan, net, out, dpi=5)


def test_tolerance_far_above_history_is_noted_not_drawn(tmp_path):
    _, net = parse_document(json.loads(_design(tmp_path).read_text()))
    fig = render_figure(_plan(deformations=(1e-6, 2e-6, 4e-6, 3e-6)), net)  # 4 um against 0.5 mm
    ax2 = fig.axes[1]
    assert not [ln for ln in ax2.lines if ln.get_gid() == "tolerance"]
    assert any(t.get_text() == "tolerance 0.5 mm, 125x the worst step (off scale)" for t in ax2.texts)
    assert ax2.get_ylim() == pytest.approx((0.0, 0.005))


def test_fit_up_gap_per_step_is_drawn_with_its_largest_value(tmp_path):
    _, net = parse_document(json.loads(_design(tmp_path).read_text()))
    plan = _plan()
    gaps = [0.0, 4e-5, 1.2e-4, None]
    plan = plan.model_copy(update={"steps": [s.model_copy(update={"fit_up_gap": g}) for s, g in zip(plan.steps, gaps)]})
    ax2 = render_figure(plan, net).axes[1]
    line = [ln for ln in ax2.lines if ln.get_gid() == "fit-up"][0]
    assert np.allclose(line.get_xdata(), [1, 2, 3]) and np.allclose(line.get_ydata(), [0.0, 0.04, 0.12])
    label = [t for t in ax2.texts if t.get_gid() == "fit-up-max"][0]
    assert label.get_text() == "fit-up 0.12 mm (step 3)"
    assert not [ln for ln in render_figure(_plan(), net).axes[1].lines if ln.get_gid() == "fit-up"]  # none recorded
