"""The interactive 3-D view of a grasp: one self-contained HTML file.

Plotly's offline HTML, with plotly.js embedded: shaded ``mesh3d`` surfaces for the hand's
capsules, its palm and the object, which the reader turns and zooms with the mouse, and
animation frames with a play button and a slider for the search. Plotly rather than a
hand-written three.js page: lighting, camera controls, animation and the offline bundle come
with it, and the page is built from Python data alone (the cost is about 4.7 MB of embedded
JavaScript per file). Works from ``file://`` without a server or a network.

The page shows, beside the scene, the numbers of the result: contact errors, penetration by
part and between fingers, and, when a verify report is given (or the result carries one), the
hold test and ε.
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..hand.volume import PART_NAMES
from .figure import OBJECT, PALM, SKIN, WARNING
from .meshes import Mesh

Array = NDArray[np.float64]
#: Coordinates are written to 0.01 mm: finer than anything the view can show, and it keeps the
#: file small.
DECIMALS = 5


@dataclass(frozen=True)
class SearchFrame:
    """One frame of the search's playback: the pose the learner proposed at ``step`` and the
    hand mesh it gives (same faces as the answer's hand mesh)."""

    step: int
    error_m: float
    hand: Mesh


@dataclass(frozen=True)
class AnswerFrame:
    """The last frame of the playback: the answer (the greedy pose after ``step`` steps, the
    scene the view opens on) and its E."""

    step: int
    error_m: float


#: Titles wrap at this many characters (plotly does not wrap them).
TITLE_WIDTH = 70


def wrap_title(text: str, width: int = TITLE_WIDTH) -> str:
    """``text`` with ``<br>`` between lines of at most ``width`` characters (plotly's line
    break; long words stay whole)."""
    import textwrap

    return "<br>".join(textwrap.wrap(text, width, break_long_words=False)) or text


def camera_eye(palm: Array | None, distance: float = 1.9) -> dict[str, object]:
    """The camera of the scene: looking from the side where the palm meets the object, from
    ``palm`` (2, 3) the palmar and radial directions in W, between the two and a little from
    above (plotly's eye is in units of the scene's half-range); z up."""
    if palm is None:
        d = np.array([1.25, 1.25, 1.25])
    else:
        d = 0.35 * palm[0] + palm[1] + np.array([0.0, 0.0, 0.35])
        d = distance * d / np.linalg.norm(d)
    return {"eye": {"x": float(d[0]), "y": float(d[1]), "z": float(d[2])},
            "up": {"x": 0.0, "y": 0.0, "z": 1.0}}


def _rgb(c: Sequence[float]) -> str:
    return "rgb({},{},{})".format(*(int(round(255 * x)) for x in c))


def _mesh_trace(mesh: Mesh, colours: list[str] | str, name: str, opacity: float = 1.0) -> dict:
    v = np.round(mesh.vertices, DECIMALS)
    trace = {
        "type": "mesh3d", "name": name, "x": v[:, 0], "y": v[:, 1], "z": v[:, 2],
        "i": mesh.faces[:, 0], "j": mesh.faces[:, 1], "k": mesh.faces[:, 2],
        "flatshading": False, "opacity": opacity, "hoverinfo": "name", "showlegend": True,
        "lighting": {"ambient": 0.45, "diffuse": 0.8, "specular": 0.15, "roughness": 0.6},
        "lightposition": {"x": 100, "y": -200, "z": 300},
    }
    if isinstance(colours, str):
        trace["color"] = colours
    else:
        trace["facecolor"] = colours
    return trace


def hand_face_colours(mesh: Mesh, warn_parts: frozenset[str]) -> list[str]:
    """Skin per face, the palm box a little darker, penetrating parts in the warning colour."""
    lut = [_rgb(WARNING if p in warn_parts else SKIN) for p in PART_NAMES] + [_rgb(PALM)]
    return [lut[g] for g in mesh.group]


def _contacts_traces(contacts: Array, normals: Array | None, length: float,
                     names: Sequence[str] = ()) -> list[dict]:
    """The contacts as markers, each labelled with the finger or part that makes it (the
    palm or any phalanx: docs/grasp_types.md), and their normals as short lines."""
    traces = [{"type": "scatter3d", "mode": "markers+text" if len(names) else "markers",
               "name": "contacts", "x": contacts[:, 0], "y": contacts[:, 1], "z": contacts[:, 2],
               "marker": {"size": 5, "color": "black", "symbol": "x"}}]
    if len(names):
        traces[0].update(text=list(names), hovertext=list(names), textposition="top center")
    if normals is not None and len(contacts):
        seg = np.full((3 * len(contacts), 3), np.nan)
        seg[0::3], seg[1::3] = contacts, contacts + length * normals
        traces.append({"type": "scatter3d", "mode": "lines", "name": "normals",
                       "x": seg[:, 0], "y": seg[:, 1], "z": seg[:, 2],
                       "line": {"color": "black", "width": 4}, "connectgaps": False})
    return traces


def _row(label: str, value: str) -> str:
    return f"<tr><th>{html.escape(label)}</th><td>{html.escape(value)}</td></tr>"


def numbers_table(doc: dict[str, object], report: dict[str, object] | None,
                  point_depths: dict[str, float] | None = None) -> str:
    """The numbers beside the scene, as HTML tables; ``point_depths``: for a result of the
    point evaluation, the capsules' depths in the block measured by the view."""
    rows = [_row("E (sum of contact errors)", f"{doc['total_error_m'] * 1e3:.2f} mm")]
    hand = doc.get("hand") or {}
    if hand:
        rows.append(_row("hand", f"{hand.get('name', 'custom')}: "
                         f"{hand['length_m'] * 1e3:.1f} x {hand['breadth_m'] * 1e3:.1f} mm"))
    errors = doc.get("contact_errors_m") or doc.get("errors_m") or {}
    for f, e in errors.items():
        rows.append(_row(f"{f} contact error", f"{e * 1e3:.2f} mm"))
    objective = doc.get("objective")  # absent in 0.2 results
    if objective and len(objective["terms"]) > 1:
        rows.append(_row("objective (searched)", f"{objective['value'] * 1e3:.2f} mm"))
        for name, v in objective["terms"].items():
            rows.append(_row(f"  {name.replace('_', ' ')}", f"{v * 1e3:.2f} mm"))
    pen = doc.get("penetration_m")
    if pen:
        rows.append(_row("max penetration", f"{pen['max'] * 1e3:.2f} mm"))
        for part, d in pen["by_part"].items():
            if d > 0:
                rows.append(_row(f"  {part}", f"{d * 1e3:.2f} mm"))
    if "self_penetration_m" in doc:
        rows.append(_row("between fingers", f"{doc['self_penetration_m'] * 1e3:.2f} mm"))
    if doc.get("grasp_type"):
        g = doc["grasp_type"]
        rows.append(_row("grasp type", f"{g['requested']} (classified: "
                                       f"{g['classified'] or 'none'})"))
    for part, c in (doc.get("part_contacts") or {}).items():
        if part in doc["contacts_m"]:
            rows.append(_row(f"  {part} contact", f"{c['side']}, {c['along']:.2f} along"))
    out = ["<h2>Result</h2><table>" + "".join(rows) + "</table>"]
    if point_depths is not None:
        deep = [_row(f"  {p}", f"{d * 1e3:.1f} mm") for p, d in point_depths.items() if d > 0]
        out.append('<p class="note">Point-only evaluation (the paper\'s eq. 3): the search '
                   "scored the fingertips only and never saw the hand's volume. The capsules' "
                   "penetration into the block, measured for this view (red beyond 1 mm):</p>"
                   + ("<table>" + "".join(deep) + "</table>" if deep else "<p>none</p>"))
    if report:
        out.append(verify_table(report))
    return "".join(out)


def movement_text(m: dict[str, object] | None, absent: str) -> str:
    """A movement of the hold report (``displacement_m``, ``rotation_deg``) as text; ``absent``
    when there is none (a phase that did not run), "not finite" for a null value (the
    simulation diverged: the report keeps JSON null)."""
    if m is None:
        return absent
    d, r = m.get("displacement_m"), m.get("rotation_deg")
    return (f"{'not finite' if d is None else f'{d * 1e3:.1f} mm'}, "
            f"{'not finite' if r is None else f'{r:.1f}°'}")


def verify_table(report: dict[str, object]) -> str:
    """The hold test (verdict, its reasons, the squeeze's and each push's movement from the
    planned pose) and ε of a verify report, as an HTML table."""
    hold = report["hold"]
    r = [_row("hold test", "passed" if hold["passed"] else "failed")]
    r += [_row("  why", reason) for reason in hold.get("reasons") or []]
    if "squeeze" in hold:
        r.append(_row("squeeze", movement_text(hold["squeeze"], "did not run")))
    for d in hold.get("directions") or []:
        r.append(_row(f"push {d.get('direction', '')}", movement_text(d, "did not run")))
    q = report.get("quality", {})
    if q:
        r.append(_row("force closure", "yes" if q["force_closure"] else "no"))
        r.append(_row("ε (Q1)", f"{q['epsilon']:.4f}"))
        if q.get("contacts") == 2 and not q["force_closure"]:
            r.append(_row("why", TWO_CONTACTS))
    if "robustness" in report:
        rb = report["robustness"]
        r.append(_row("robustness", f"{rb['passed_share']:.0%} of {rb['trials']}"))
    return "<h2>Verify</h2><table>" + "".join(r) + "</table>"


#: Why two contacts give no force closure and ε = 0 (the verify report's ε is Q1).
TWO_CONTACTS = ("two point contacts with friction cannot resist a torque about the line "
                "through them, so no force closure and ε = 0 whatever the grasp; the hold test "
                "is the measure of a two-finger grasp")


def grasp_figure(hand: Mesh, warn_parts: frozenset[str], object_mesh: Mesh | None,
                 contacts: Array, normals: Array | None, title: str,
                 frames: Sequence[SearchFrame] = (), contact_names: Sequence[str] = (),
                 answer: AnswerFrame | None = None, palm: Array | None = None) -> dict:
    """The plotly figure (a plain dict) of a grasp: the search frames, then the answer as the
    last (where the slider starts); contacts labelled by ``contact_names`` (the finger or
    part); the camera from the palm's side (:func:`camera_eye`)."""
    data = [_mesh_trace(hand, hand_face_colours(hand, warn_parts), "hand")]
    if object_mesh is not None:
        data.append(_mesh_trace(object_mesh, _rgb(OBJECT), "object", opacity=0.75))
    data += _contacts_traces(contacts, normals, length=0.02, names=contact_names)
    pts = [hand.vertices, contacts] + ([object_mesh.vertices] if object_mesh is not None else [])
    for f in frames:
        pts.append(f.hand.vertices)
    pts = np.concatenate(pts)
    lo, hi = pts.min(0), pts.max(0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 + 0.01
    axes = {f"{a}axis": {"range": [float(c - half), float(c + half)], "title": f"{a.upper()} (m)"}
            for a, c in zip("xyz", centre, strict=True)}
    layout: dict[str, object] = {
        "title": {"text": wrap_title(title), "x": 0.5},
        "margin": {"l": 0, "r": 0, "t": 60, "b": 0},
        "scene": {**axes, "aspectmode": "cube", "camera": camera_eye(palm)},
        "legend": {"x": 0.01, "y": 0.98}, "uirevision": "keep",
    }
    fig: dict[str, object] = {"data": data, "layout": layout}
    if frames:
        shown = [*frames, SearchFrame(answer.step, answer.error_m, hand)] if answer else frames
        names = [str(f.step) for f in frames] + (["answer"] if answer else [])
        titles = [f"search step {f.step}: proposed pose, E = {f.error_m * 1e3:.1f} mm"
                  for f in frames] + ([wrap_title(title)] if answer else [])
        fig["frames"] = [{
            "name": n, "traces": [0],
            "data": [{"type": "mesh3d", "x": np.round(f.hand.vertices[:, 0], DECIMALS),
                      "y": np.round(f.hand.vertices[:, 1], DECIMALS),
                      "z": np.round(f.hand.vertices[:, 2], DECIMALS)}],
            "layout": {"title": {"text": t, "x": 0.5}},
        } for n, f, t in zip(names, shown, titles, strict=True)]
        anim = {"frame": {"duration": 120, "redraw": True}, "transition": {"duration": 0},
                "mode": "immediate", "fromcurrent": True}
        layout["updatemenus"] = [{
            "type": "buttons", "direction": "left", "x": 0.02, "y": 0.02, "xanchor": "left",
            "yanchor": "bottom", "buttons": [
                {"label": "▶ play the search", "method": "animate", "args": [None, anim]},
                {"label": "❚❚ pause", "method": "animate",
                 "args": [[None], {**anim, "frame": {"duration": 0, "redraw": True}}]},
            ]}]
        labels = [f"proposal at step {f.step}, E = {f.error_m * 1e3:.1f} mm" for f in frames]
        if answer:
            labels.append(f"the answer, after step {answer.step}, "
                          f"E = {answer.error_m * 1e3:.1f} mm")
        # the tick labels would overlap: hidden; the current one is written above the slider
        layout["sliders"] = [{
            "x": 0.25, "len": 0.72, "y": 0.02, "active": len(names) - 1,
            "currentvalue": {"prefix": "shown: ", "font": {"size": 13, "color": "#222"}},
            "font": {"size": 1, "color": "rgba(0,0,0,0)"},
            "steps": [{"label": lab, "method": "animate",
                       "args": [[n], {**anim, "frame": {"duration": 0, "redraw": True}}]}
                      for n, lab in zip(names, labels, strict=True)]}]
    return fig


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; font-family: sans-serif; display: flex; height: 100vh; }}
#panel {{ width: 300px; padding: 12px; overflow-y: auto; background: #f6f6f4;
          border-right: 1px solid #ddd; font-size: 13px; }}
#panel h1 {{ font-size: 16px; overflow-wrap: anywhere; }}
#panel h2 {{ font-size: 14px; margin-top: 18px; }} .note {{ color: #8a3b00; }}
#panel th {{ text-align: left; font-weight: normal; padding-right: 10px; color: #444; }}
#view {{ flex: 1; min-width: 0; }}
</style></head>
<body><div id="panel"><h1>{title}</h1>{numbers}<p style="color:#666">Drag to turn, scroll
to zoom. Parts drawn red penetrate the object.</p></div>
<div id="view">{plot}</div></body></html>
"""


def grasp_html(figure: dict, title: str, numbers: str) -> str:
    """The whole page: the numbers panel and the plotly figure, plotly.js embedded."""
    import plotly.io as pio

    plot = pio.to_html(json.loads(json.dumps(figure, cls=_NumpyJSON)), full_html=False,
                       include_plotlyjs=True, div_id="grasp", default_width="100%",
                       default_height="100vh", auto_play=False,
                       config={"responsive": True, "displaylogo": False}, validate=False)
    return PAGE.format(title=html.escape(title), numbers=numbers, plot=plot)


class _NumpyJSON(json.JSONEncoder):
    def default(self, o: object) -> object:
        if isinstance(o, np.ndarray):
            return [None if isinstance(x, float) and x != x else x for x in o.tolist()]
        if isinstance(o, np.generic):
            return o.item()
        return super().default(o)
