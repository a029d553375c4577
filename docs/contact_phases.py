"""Draw docs/contact_phases.png: the contact rule's kind per phase of an assembly and an extrusion step.

Run from the repository root: ``python docs/contact_phases.py``. The phases and their kinds are read
from the registered templates (``barcli.motion.templates.TEMPLATES``), so the picture shows what
the planner and ``barcli check`` apply; the geometry is a schematic at the default clearances.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, FancyBboxPatch, Polygon, Rectangle  # noqa: E402

import barcli.motion.processes  # noqa: E402,F401  (registers the built-in templates)
from barcli.collision.contact import DEFAULT_CLEARANCE, DEFAULT_CONTACT_TOLERANCE, DEFAULT_INSERTION_LENGTH  # noqa: E402
from barcli.motion.templates import TEMPLATES  # noqa: E402

COLOUR = {"clear": "#4c9a2a", "insert": "#d9822b", "release": "#8e5ea2", "nozzle": "#2a7ab0"}
WHAT = {"clear": f"clear: robot, tool, held bar >= {DEFAULT_CLEARANCE * 1000:g} mm from bars, obstacles, floor",
        "insert": f"insert: held bar may touch its joined bars at the joint, <= design overlap + "
                  f"{DEFAULT_CONTACT_TOLERANCE * 1000:g} mm",
        "release": "release: the gripper may touch the bar it lets go of (first configuration and segment)",
        "nozzle": "nozzle: only the nozzle tip may touch the element printed and those at its node"}


def _strip(ax, y: float, steps: list[tuple[str, str, str]], title: str) -> None:
    """A row of phase boxes: (label, kind, kind of the first configuration or "")."""
    x = 0.0
    ax.text(-0.2, y + 0.35, title, ha="right", va="center", fontsize=10, weight="bold")
    for label, kind, first in steps:
        w = max(1.0, 0.105 * len(label) + 0.3)
        ax.add_patch(FancyBboxPatch((x, y), w, 0.7, boxstyle="round,pad=0.02", fc=COLOUR[kind], ec="white",
                                    alpha=0.9))
        if first:
            ax.add_patch(Rectangle((x, y), 0.18, 0.7, fc=COLOUR[first], ec="white"))
        ax.text(x + w / 2 + (0.09 if first else 0), y + 0.35, label, ha="center", va="center", color="white",
                fontsize=8.5)
        x += w + 0.08


def _phases(template: str) -> list[tuple[str, str, str]]:
    t = TEMPLATES[template]
    return [(f"{template} {p.name}" if p.name != template else template, p.contact, p.first_contact or "")
            for p in t.phases]


def main(out: Path = Path(__file__).parent / "contact_phases.png") -> None:
    fig = plt.figure(figsize=(12.5, 6.6))
    # -- timelines
    ax = fig.add_axes([0.16, 0.72, 0.82, 0.25])
    ax.set_xlim(0, 11.6)
    ax.set_ylim(-0.3, 2.2)
    ax.axis("off")
    _strip(ax, 1.3, [("transit", "clear", "")] + _phases("pick") [:2] + [("transfer", "clear", "")]
           + _phases("place"), "assembly")
    _strip(ax, 0.2, [("transit", "clear", "")] + _phases("extrude"), "extrusion")
    # -- assembly: bar B placed on bar A (cross-sections), its approach and insertion
    a1 = fig.add_axes([0.04, 0.06, 0.44, 0.6])
    r, c, L = 13.0, DEFAULT_CLEARANCE * 1000, DEFAULT_INSERTION_LENGTH * 1000
    a1.add_patch(Circle((0, 0), r, fc="#bbbbbb", ec="k"))
    a1.add_patch(Circle((0, 0), r + c, fill=False, ls=":", ec="k"))
    a1.text(0, 0, "built bar\n(joined)", ha="center", va="center", fontsize=8)
    a1.add_patch(Circle((40, -4), r, fc="#bbbbbb", ec="k"))
    a1.add_patch(Circle((40, -4), r + c, fill=False, ls=":", ec="k"))
    a1.text(40, -4, "built bar\n(not joined)", ha="center", va="center", fontsize=8)
    final = (0.0, 2 * r)
    d = (-0.35, 0.94)  # the approach direction, leaving the contact
    start_ins = (final[0] + d[0] * L, final[1] + d[1] * L)
    start = (final[0] + d[0] * 48, final[1] + d[1] * 48)
    a1.plot([start[0], start_ins[0]], [start[1], start_ins[1]], color=COLOUR["clear"], lw=4)
    a1.plot([start_ins[0], final[0]], [start_ins[1], final[1]], color=COLOUR["insert"], lw=4)
    for p, ls in ((start, "-"), (start_ins, "--"), (final, "-")):
        a1.add_patch(Circle(p, r, fill=False, ec="#555555", ls=ls))
    a1.annotate(f"last insertion_length = {L:g} mm of bar travel:\ninsert (touch the joined bar at the joint)",
                xy=(start_ins[0] * 0.5, (start_ins[1] + final[1]) * 0.5), xytext=(22, 40), fontsize=8,
                arrowprops=dict(arrowstyle="->", color=COLOUR["insert"]))
    a1.annotate("approach: >= clearance from every bar,\nthe joined one included", xy=(start[0] * 0.8, start[1] * 0.9),
                xytext=(-80, 75), fontsize=8, arrowprops=dict(arrowstyle="->", color=COLOUR["clear"]))
    a1.annotate(f"clearance {c:g} mm (dotted)", xy=(r + c, 0), xytext=(-75, -20), fontsize=8,
                arrowprops=dict(arrowstyle="->"))
    # gripper fingers at release
    for sx in (-1, 1):
        a1.add_patch(Rectangle((sx * (r + 0.5) - (6 if sx < 0 else 0), 2 * r), 6, 22, fc=COLOUR["release"], alpha=0.7))
    a1.annotate("release: the fingers may touch\nthe bar they let go of", xy=(r + 3, 2 * r + 18), xytext=(22, 62),
                fontsize=8, color=COLOUR["release"], arrowprops=dict(arrowstyle="->", color=COLOUR["release"]))
    a1.set_xlim(-80, 90)
    a1.set_ylim(-25, 85)
    a1.set_aspect("equal")
    a1.set_title("assembly place (cross-sections, mm)", fontsize=10)
    a1.axis("off")
    # -- extrusion: the nozzle printing along +x, printed part solid
    a2 = fig.add_axes([0.52, 0.06, 0.45, 0.6])
    a2.plot([-40, 0], [0, 0], color="#555555", lw=5)
    a2.plot([0, 40], [0, 0], color="#555555", lw=5, ls=":", alpha=0.5)
    a2.plot([-40, -40 - 20], [0, 25], color="#555555", lw=5)
    a2.text(-20, -6, "printed so far (stands)", ha="center", fontsize=8)
    a2.text(22, -6, "not printed yet", ha="center", fontsize=8, alpha=0.6)
    a2.text(-52, 27, "element at the node", fontsize=8)
    # hot end: tip, cone, heater, body
    a2.add_patch(Rectangle((-1, 4), 2, 5.5, fc=COLOUR["nozzle"]))
    a2.add_patch(Polygon([(-4, 11), (4, 11), (4, 20), (-4, 20)], fc="#999999"))
    a2.add_patch(Rectangle((-15, 20), 30, 20, fc="#999999"))
    a2.add_patch(Rectangle((-30, 40), 60, 40, fc="#cccccc"))
    a2.annotate("nozzle tip: may touch the element printed\nand the elements meeting at its node", xy=(1, 6),
                xytext=(12, 10), fontsize=8, color=COLOUR["nozzle"], arrowprops=dict(arrowstyle="->"))
    # the nozzle rule names no clearance: distance >= 0 (no contact), not the assembly's clearance
    a2.text(16, 30, "cone, heater, body, robot: no contact\n(distance >= 0) with any element, the one\nprinted "
            "included, obstacles or the floor", fontsize=8, va="center")
    a2.annotate("", xy=(0, 95), xytext=(0, 82), arrowprops=dict(arrowstyle="->", lw=2, color=COLOUR["nozzle"]))
    a2.text(2, 92, "retreat: nozzle rule, the element just printed stands", fontsize=8)
    a2.set_xlim(-70, 70)
    a2.set_ylim(-15, 100)
    a2.set_aspect("equal")
    a2.set_title("extrusion (side view, mm)", fontsize=10)
    a2.axis("off")
    handles = [Rectangle((0, 0), 1, 1, fc=COLOUR[k]) for k in COLOUR]
    fig.legend(handles, [WHAT[k] for k in COLOUR], loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
