"""The predicted-response report: one self-contained, deterministic HTML file.

One function per section, each driven by the prediction's own data. Figures are
matplotlib SVGs embedded as data URIs, built without pyplot (no global state); the
finger's parts are shown in 3-D by :func:`export.mesh_viewer` (the meshes embedded,
no network). No time stamps: the same prediction always gives the same bytes.
"""

from __future__ import annotations

import base64
import html
import io

import numpy as np

from ._design import Design, design_table

__all__ = ["MEASURED", "SECTIONS", "render_report"]

SECTIONS = (
    ("summary", "Summary"),
    ("design", "Design"),
    ("parts", "The finger in 3-D"),
    ("section", "Cross-section and membrane"),
    ("strain", "Strain against position"),
    ("ghosts", "Ghosts"),
    ("depth", "Depth of contact"),
    ("selectivity", "Feature-size selectivity"),
    ("image", "Predicted scan image"),
    ("methods", "Methods"),
)
#: The section a report gains when a measured scan is compared (before "methods").
MEASURED = ("measured", "Measured vs predicted")

_CSS = """
body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222;line-height:1.4}
h1{font-size:1.6em}h2{font-size:1.25em;border-bottom:1px solid #ccc;margin-top:2em}
table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ccc;padding:2px 8px;
text-align:left}th{background:#f3f3f3}img{max-width:100%}.note{color:#555}
"""


def _svg(fig) -> str:
    """The figure as SVG, crisp at any zoom (text kept as text, so small).

    With fixed ids and no date: the same figure gives the same bytes.
    """
    import matplotlib

    buf = io.BytesIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "fingerdesign"}):
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    return "data:image/svg+xml;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _img(fig, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="{_svg(fig)}">'


def _subplots(*shape, figsize, squeeze=True, gridspec_kw=None):
    """A figure and its axes without pyplot (no backend chosen, nothing kept)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*shape, squeeze=squeeze, gridspec_kw=gridspec_kw)


def _grid(w: float, h: float, right: float = 0.25, wspace: float = 0.3, hspace: float = 0.6):
    """Fixed margins for a w x h inch figure (inches turned into fractions).

    Room for tick labels, axis labels and a title, without a layout engine (which measured
    every text twice and took most of a report's time).
    """
    return {
        "left": 0.8 / w,
        "right": 1 - right / w,
        "bottom": 0.6 / h,
        "top": 1 - 0.4 / h,
        "wspace": wspace,
        "hspace": hspace,
    }


#: inches: a scan image's panel on the page (72 pt an inch, 4/3 px a pt: 432 px wide)
PANEL_WIDTH = 4.5


def _axes_at(fig, left: float, bottom: float, width: float, height: float):
    """Axes placed in inches from the figure's lower left corner."""
    w, h = fig.get_size_inches()
    return fig.add_axes((left / w, bottom / h, width / w, height / h))


def _scan_grid(count: int, cols: int, box):
    """A figure of ``count`` scan-image panels, ``cols`` a row, and a colour bar's axes.

    Each panel is :data:`PANEL_WIDTH` wide and as tall as the scan's ``box``
    (x0, x1, y0, y1, mm) makes it at equal scales (within 0.9 to 4.5 in; beyond, the
    image is stretched), so the figure holds the images and their labels and nothing
    else. Panels in a row share their y axis: only the first is labelled.
    """
    from matplotlib.figure import Figure

    bw, bh = box[1] - box[0], box[3] - box[2]
    ph = min(max(PANEL_WIDTH * bh / bw, 0.9), 4.5) if bw > 0 and bh > 0 else 0.9
    cols = min(cols, count)
    rows = -(-count // cols)
    left, gap, bar = 0.75, 0.3, 1.15  # the y label and ticks; between panels; colour bar
    above, below = 0.35, 0.5  # a panel's title; its x ticks and label
    width = left + cols * PANEL_WIDTH + (cols - 1) * gap + bar
    height = rows * (ph + above + below)
    fig = Figure(figsize=(width, height))
    axes = []
    for k in range(count):
        r, c = divmod(k, cols)
        bottom = height - (r + 1) * (ph + above + below) + below
        ax = _axes_at(fig, left + c * (PANEL_WIDTH + gap), bottom, PANEL_WIDTH, ph)
        if c:
            ax.tick_params(labelleft=False)
        axes.append(ax)
    cax = _axes_at(fig, width - bar + 0.15, below, 0.15, height - below - above)
    return fig, axes, cax


def _ylabel(ax, k: int, cols: int, label: str = "y (mm)") -> None:
    ax.set_ylabel(label if k % cols == 0 else "")


def _pos(x: float) -> str:
    """A position across the finger, mm, as the page writes it everywhere."""
    return f"{x:+.2f}"


def _strain(v: float) -> str:
    """A strain, as the page writes it everywhere."""
    return f"{v:.4g}"


def _table(rows, head) -> str:
    out = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>")
    return "".join(out) + "</table>"


def _flat(d: dict, prefix: str = ""):
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from _flat(v, key + ".")
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for i, item in enumerate(v):
                yield from _flat(item, f"{key}[{i}].")
        else:
            yield key, v


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return "-" if v is None else str(v)


def render_report(
    pred,
    title: str | None = None,
    timings: bool = False,
    measured: dict | None = None,
) -> str:
    """The report of a prediction (:func:`fingerdesign.predict`) as an HTML string.

    The same prediction always gives the same bytes. Wall times vary from run to run,
    so the methods table shows them only when ``timings`` is set. ``measured``
    (``{"images": rig ScanImages, "comparison": rig Comparison, "source": str}``)
    adds the measured-vs-predicted section, and the title and summary say so.

    Parameters
    ----------
    pred : Prediction
    title : str, optional
        Default: "Predicted (and measured) response of NAME".
    timings : bool
        Show the methods' wall times.
    measured : dict, optional
        ``{"images", "comparison", "source"}``.

    Returns
    -------
    str
        The page.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> d = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 4, "ny": 2})
    >>> html = fd.render_report(fd.predict(d))
    >>> html.startswith("<!DOCTYPE html>"), "http://" in html or "https://" in html
    (True, False)
    """
    return Draft(pred, title, timings).page(measured)


class Draft:
    """A prediction's report drawn but for its measured section, which :meth:`page` adds.

    The prediction's figures are most of a report's time: a pipeline draws them while a
    scan is still running, and the measured section once it is compared.
    """

    def __init__(self, pred, title: str | None = None, timings: bool = False) -> None:
        self._pred, self._title = pred, title
        with _style():
            self._head, self._tail = _render(pred, timings)

    def page(self, measured: dict | None = None) -> str:
        """The report's HTML, with the measured-vs-predicted section if ``measured``.

        The title and the summary cover what the page holds: the prediction, and the
        measurement when there is one.
        """
        pred = self._pred
        body = []
        if measured is not None:
            with _style():
                body = [_section("measured", _measured(measured))]
        what = "Predicted and measured" if measured is not None else "Predicted"
        title = self._title or f"{what} response of {pred.design.name}"
        front = [
            f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>'
            f"{html.escape(title)}</title><style>{_CSS}</style></head><body>",
            f"<h1>{html.escape(title)}</h1>",
            f'<p class="note">Target feature: {html.escape(_target(pred))}. Strains are '
            "dimensionless (dR/R = gauge factor x strain); lengths in mm.</p>",
            _summary(pred, measured),
        ]
        return "".join(front + self._head + body + self._tail)


def _style():
    """The figures' settings, for them only.

    They are built without pyplot and with their own font size: the session's backend
    and settings stay as they were (a notebook's too).
    """
    import matplotlib

    return matplotlib.rc_context({"font.size": 9, "axes.titley": 1.0})


def _section(key: str, body: str) -> str:
    label = dict((*SECTIONS, MEASURED))[key]
    return f'<section id="{key}"><h2>{html.escape(label)}</h2>{body}</section>'


def _peak(pred) -> tuple[float, float]:
    """The strongest position and its strain: the one peak the page quotes everywhere."""
    k = int(np.argmax(pred.curve.strain))
    return float(pred.positions[k]), float(pred.curve.strain[k])


def _design_tables(pred) -> str:
    """The parameters that differ from a default design's, and the rest folded away.

    A table's parameters are compared one by one; a list (the bumps, the distractors,
    the touch depths) as a whole, and shown whole where it differs.
    """
    default = design_table(Design())
    rows, rest = [], []
    for key, value in design_table(pred.design).items():
        if isinstance(value, dict):
            base = dict(_flat(default.get(key) or {}, key + "."))
            for k, v in _flat(value, key + "."):
                same = k in base and base[k] == v
                (rest if same or v is None else rows).append((k, _fmt(v), pred.unit_of(k)))
            continue
        same = key != "name" and key in default and default[key] == value
        flat = list(_flat({key: value})) if value != [] else [(key, "none")]
        for k, v in flat:
            row = (k, _fmt(v), pred.unit_of(k))
            (rest if same or value is None else rows).append(row)
    head = ("parameter", "value", "unit")
    return (
        _table(rows, head)
        + f"<details><summary>The other {len(rest)} parameters (at their defaults, or "
        "not set)</summary>" + _table(rest, head) + "</details>"
    )


def _render(pred, timings) -> tuple[list[str], list[str]]:
    """The report's sections in two parts: before the measured section's place and after."""
    parts = []

    def section(key: str, body: str) -> None:
        parts.append(_section(key, body))

    section("design", _design_tables(pred))
    section("parts", _parts(pred))
    peak_x, peak_s = _peak(pred)
    section("section", _section_figure(pred, peak_x, peak_s))
    band = (
        f"<p>The band: 5-95 % of the strain over {pred.band_samples} draws of the "
        "design's tolerances.</p>"
        if pred.band is not None
        else ""
    )
    section("strain", _img(_strain_figure(pred), "strain against position") + band)

    g = pred.ghosts
    rows = [(_pos(x), _strain(h)) for x, h in zip(g.positions, g.heights, strict=True)]
    section(
        "ghosts",
        _table(rows, ("peak at x (mm)", "strain")) + f"<p>{html.escape(_ghost_note(pred))}.</p>",
    )

    d, touch = pred.depth, pred.touch
    if touch is not None:  # beside it, the rig's touch depth: primary and ghost
        fig, (ax, bx) = _subplots(1, 2, figsize=(10, 3.2), gridspec_kw=_grid(10, 3.2, wspace=0.35))
    else:
        fig, ax = _subplots(figsize=(5.5, 3.2), gridspec_kw=_grid(5.5, 3.2))
    ax.plot(d.y_max, d.peak_strain, "o", label="peak strain")
    yy = np.linspace(d.y_max.min(), d.y_max.max(), 100)
    ax.plot(yy, d.fitted(yy), "-", label=f"quadratic fit, R² = {d.r_squared:.5f}")
    ax.set_xlabel("maximum penetration y_max (mm)")
    ax.set_ylabel("peak strain")
    ax.legend(fontsize=8)
    text = f"<p>{html.escape(_depth_text(d))}</p>"
    if touch is not None:
        bx.plot(touch.depths, touch.primary, "o-", label="primary (over the sensing groove)")
        bx.plot(touch.depths, touch.ghost, "s--", label="ghost (beside it)")
        bx.set_xlabel("touch depth below first contact (mm)")
        bx.set_ylabel("strain")
        bx.set_title("the rig's touch, at fixed heights", fontsize=9)
        bx.legend(fontsize=8)
        rows = [
            (
                f"{r['depth_mm']:g}",
                _strain(r["primary_strain"]),
                _strain(r["ghost_strain"]),
                "-" if r["ghost_over_primary"] is None else f"{r['ghost_over_primary']:.2f}",
            )
            for r in touch.rows()
        ]
        text += _table(rows, ("touch depth (mm)", "primary", "ghost", "ghost / primary"))
        text += f"<p>{html.escape(_touch_text(touch))}</p>"
    section("depth", _img(fig, "depth of contact") + text)

    s = pred.selectivity
    if pred.best_width is not None:  # and beside it, the variants' scores
        fig, (a, b) = _subplots(1, 2, figsize=(10, 3.4), gridspec_kw=_grid(10, 3.4, wspace=0.35))
    else:
        fig, a = _subplots(figsize=(5.5, 3.4), gridspec_kw=_grid(5.5, 3.4))
    a.plot(s.widths, s.peak_strain, "o-")
    a.set_xlabel("feature base width (mm)")
    a.set_ylabel("peak strain")
    a.set_title("caps of growing width on this finger's section", fontsize=9)
    if pred.best_width is not None:
        b.set_ylabel("target / strongest distractor")
        b.plot(pred.best_candidates, pred.best_scores, "s-")
        which = "insert's groove" if pred.design.insert is not None else "groove"
        b.set_xlabel(f"the {which}'s width in variants of this design (mm)")
        b.set_title(_wrapped(f"telling the target from {_distractors(pred)}"), fontsize=9)
        best = (
            f"Among variants of this design that differ only in the {which}'s width, the "
            f"one that best tells the target ({_target(pred)}) from {_distractors(pred)} "
            f"is {pred.best_width:g} mm wide."
        )
    else:
        best = "Best groove width: not applicable (this finger has no groove to vary)."
    section(
        "selectivity",
        _img(fig, "selectivity")
        + f"<p>{html.escape(_selectivity_text(s))} {html.escape(best)}</p>",
    )
    section("image", _image_section(pred))

    cut = len(parts)  # the measured section's place
    head = ["analysis", "method: positions", "membrane model: positions", "max error bound"]
    rows = [
        [
            r["analysis"],
            ", ".join(f"{k}: {v}" for k, v in r["methods"].items()),
            ", ".join(f"{k}: {v}" for k, v in r.get("levels", {}).items()),
            f"{r['max_error_bound']:.2g}",
        ]
        for r in pred.methods
    ]
    if timings:
        head.append("time (s)")
        for row, r in zip(rows, pred.methods, strict=True):
            row.append(f"{r['seconds']:.3f}")
    tail = (
        "; wall times of this run."
        if timings
        else "; wall times are left out so that the report is reproducible "
        "(<code>--timings</code> adds them)."
    )
    section(
        "methods",
        _table(rows, head)
        + '<p class="note">Which solver answered where (positions per method), which '
        "membrane model (taut string, thick membrane between offset curves, elastic), and "
        "the largest error bound reported (absolute strain)" + tail + "</p>",
    )
    parts.append("</body></html>\n")
    return parts[:cut], parts[cut:]


def _wrapped(text: str, width: int = 56) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width))


def _section_figure(pred, peak_x: float, peak_s: float) -> str:
    """The finger's section with the plate and the membrane at the strongest position.

    At equal scales, the figure as tall as its content: the axes' height follows the
    section's aspect (at least 0.8 in, the plate shown deeper where it is flatter).
    """
    from matplotlib.figure import Figure

    sol, prof = pred.peak, pred.profile
    fx = prof.x + sol.shift
    fz = prof.z + sol.lift
    xr = float(fx[-1] - fx[0])
    top = float(fz.max()) + 0.5
    aw = 9.0
    top = max(top, -0.3 + 0.8 * xr / aw)  # at least 0.8 in tall
    ah = aw * (top + 0.3) / xr
    if ah > 4.0:
        ah, aw = 4.0, 4.0 * xr / (top + 0.3)
    left, right, below, above = 0.75, 0.25, 0.55, 0.4
    fig = Figure(figsize=(left + aw + right, below + ah + above))
    ax = _axes_at(fig, left, below, aw, ah)
    ax.fill_between(fx, fz, top, color="#c8c8d8", label="finger (section at y = 0)")
    xs = np.linspace(fx[0], fx[-1], 1500)
    ax.fill_between(xs, -0.3, pred.dot.height_at(xs), color="#d8c8a8", label="plate and dot")
    ax.plot(sol.membrane.x, sol.membrane.z, color="tab:red", lw=1.5, label="membrane")
    ax.set_xlim(fx[0], fx[-1])
    ax.set_ylim(-0.3, top)
    ax.set_aspect("auto")  # the box is drawn at the data's aspect
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.legend(
        loc="lower right",
        bbox_to_anchor=(1.0, 1.0),
        ncol=3,
        fontsize=8,
        frameon=False,
        borderaxespad=0.2,
    )
    return _img(fig, "cross-section") + (
        f"<p>Dot at x = {_pos(peak_x)} mm in finger coordinates, the strongest position: "
        f"strain {_strain(peak_s)}, lift {sol.lift:.3g} mm, method {sol.method.value}, error "
        f"bound {sol.error_bound:.2g}. Free spans of the membrane: "
        + ", ".join(f"{a:.3g}..{b:.3g}" for a, b in sol.free_spans)
        + " mm.</p>"
    )


def _ghost_note(pred) -> str:
    """What the peaks say, in the numbers the page shows for them.

    Their spacing is the difference of the positions as written (rounded, so that the
    table's two positions and the spacing never disagree), and the feature's width the
    groove's minus it.
    """
    g = pred.ghosts
    if len(g.positions) < 2:
        return g.note
    spacing = float(_pos(g.positions[-1])) - float(_pos(g.positions[0]))
    note = f"{len(g.positions)} peaks, {spacing:.2f} mm apart: ghosts of one feature"
    groove = pred.design.groove.width if pred.design.groove is not None else None
    if g.feature_width is not None and groove is not None:
        note += (
            f"; the feature is smaller than the {groove:g} mm groove, about "
            f"{groove - spacing:.2f} mm wide (the groove's width less the spacing)"
        )
    return note


def _label_levels(xs, width: float) -> list[int]:
    """The level of each label ``width`` wide (data units) at increasing ``xs``.

    Each at the lowest level where it fits beside the ones before: none overlap.
    """
    ends: list[float] = []  # per level: where its last label ends
    out = []
    for x in xs:
        lv = next((i for i, end in enumerate(ends) if x - width / 2 > end), len(ends))
        if lv == len(ends):
            ends.append(-np.inf)
        ends[lv] = x + width / 2
        out.append(lv)
    return out


def _strain_figure(pred):
    """Strain against position with the peaks marked and labelled, and the notches'."""
    fig, (a, b) = _subplots(1, 2, figsize=(11, 3.4), gridspec_kw=_grid(11, 3.4))
    x, s = pred.positions, pred.curve.strain
    a.plot(x, s, color="k")
    if pred.band is not None:
        lo, hi = pred.band
        a.fill_between(
            x,
            lo,
            hi,
            color="tab:blue",
            alpha=0.25,
            lw=0,
        )
    g = pred.ghosts
    a.plot(g.positions, g.heights, "v", color="tab:red", ms=5, gid="peak-marker")
    # The labels above their markers, inside the frame: levels where two would overlap,
    # and room above the curve for them (in points: 8 to the label, 11 a level, 12 tall).
    box, (fw, fh) = a.get_position(), fig.get_size_inches()
    w_pt, h_pt = box.width * fw * 72, box.height * fh * 72
    x0, x1 = float(x[0]), float(x[-1])
    chars = max((len(_pos(p)) for p in g.positions), default=5)
    label_w = chars * 0.62 * 8 / w_pt * (x1 - x0)  # e.g. "+1.75" at 8 pt
    order = np.argsort(g.positions)
    levels = np.zeros(len(order), dtype=int)
    levels[order] = _label_levels(g.positions[order], label_w * 1.15)
    hi_data = float(max(s.max(), pred.band[1].max() if pred.band is not None else 0.0)) or 1.0
    bottom = -0.04 * hi_data
    top = 1.05 * hi_data
    for h, lv in zip(g.heights, levels, strict=True):
        f = (8 + 11 * lv + 12) / h_pt
        top = max(top, (h - f * bottom) / (1 - f))
    a.set_ylim(bottom, top)
    a.set_xlim(x0, x1)
    for px, ph, lv in zip(g.positions, g.heights, levels, strict=True):
        ha = "left" if px - label_w / 2 < x0 else "right" if px + label_w / 2 > x1 else "center"
        a.annotate(
            _pos(px),
            (px, ph),
            textcoords="offset points",
            xytext=(0, 8 + 11 * lv),
            ha=ha,
            va="bottom",
            fontsize=8,
            color="tab:red",
            gid="peak-label",
        )
    a.set_xlabel("dot position in finger coordinates (mm)")
    a.set_ylabel("strain")
    a.set_title("this design (CAD section)")
    for w, sw in pred.comparison.items():
        b.plot(sw.feature_x, sw.strain, label=f"notch {w:g} mm")
    b.set_xlabel("dot position from the notch's left corner, x1 (mm)")
    b.set_ylabel("strain")
    b.set_title("comparison notches (clamps at the corners, gauge = width)")
    b.legend(fontsize=8)
    return fig


def _image_section(pred) -> str:
    """The predicted scan image, strip by strip, two to a row, on one colour scale."""
    img = pred.image
    n = img.shape[0]
    fig, axes, cax = _scan_grid(n, 2, pred.image_box)
    vmax = float(img.max()) or 1.0
    for k, ax in enumerate(axes):  # one colour scale across the strips
        pred.plot(
            ax, strip=k, colorbar=False, cmap="viridis", vmax=vmax, aspect="auto", gid="scan-image"
        )
        ax.set_title(f"strip {k + 1} (+: the dots)")
        _ylabel(ax, k, 2)
    fig.colorbar(axes[-1].images[0], cax=cax, label="strain")
    dots = ", ".join(f"({x:.1f}, {y:.1f})" for x, y in pred.plate.dots[:12])
    if pred.printed is not None and "surface" in pred.printed:
        px0, px1, py0, py1 = pred.plate.extent
        what = (
            f"The surface {html.escape(repr(pred.text))} ({type(pred.plate).__name__}, "
            f"x {px0:.1f}..{px1:.1f}, y {py0:.1f}..{py1:.1f} mm, {pred.plate.features} features)"
        )
    else:
        what = (
            f"{'Braille text' if pred.printed is None else 'The printed plate'} "
            f"{html.escape(repr(pred.text))} ({len(pred.plate.dots)} dots, first at {dots})"
        )
    return _img(fig, "predicted scan image") + (
        f"<p>{what} scanned at the design's grid, each strip at its own y and averaged "
        f"over its width. {html.escape(_placement_text(pred))}</p>"
    )


def _parts(pred) -> str:
    """The finger's parts in 3-D, as designed (design coordinates, membrane side down)."""
    import export

    if not pred.parts:
        return "<p>No meshes of the parts were made for this prediction.</p>"
    n = sum(len(m.faces) for m in pred.parts.values())
    return export.mesh_viewer(pred.parts) + (
        f'<p class="note">Seen from below, the membrane side: {len(pred.parts)} parts, '
        f"{n} triangles, meshed to {pred.parts_tolerance:g} mm for viewing (the print "
        "files are meshed finer).</p>"
    )


def _placement_text(pred) -> str:
    """How the image's finger was placed and which membrane model answered."""
    p, level = pred.placement, pred.level
    if p is None:
        return ""
    phi = p.compliance
    give = (
        "the rig holds it there and a dot under the finger's solid parts sinks as a whole "
        "instead of lifting it"
        if phi == 0
        else "riding contact: a dot under the finger's margin lifts the whole finger"
        if phi == 1
        else f"a share {phi:g} of what would press into the finger lifts it, the dots take the rest"
    )
    return (
        f"The rig's fixed height: the finger held {p.height:.3g} mm above the plate; {give}. "
        f"The finger is one rigid body over the plate under its whole footprint. Membrane "
        f"model: {level}."
    )


def _dots_on(ax, dots, strip_offset: float, box, marker="+", color="white") -> None:
    """Mark ``dots`` (x, y, mm) where a strip at ``strip_offset`` sees them.

    A dot at (X, Y) is under the strip when the finger's centre is at (X, Y - offset).
    """
    if len(dots) == 0:
        return
    dx, dy = dots[:, 0], dots[:, 1] - strip_offset
    inside = (dx >= box[0]) & (dx <= box[1]) & (dy >= box[2]) & (dy <= box[3])
    ax.plot(dx[inside], dy[inside], marker, color=color, ms=5, mew=0.8)


def _measured_rows(measured: dict) -> dict:
    """The comparison's numbers as the page writes them (label -> text), in its order."""
    ims, cmp_ = measured["images"], measured["comparison"]
    s = cmp_.summary()
    rows = {
        "source": measured.get("source", "-"),
        "touches (or lines) recorded": f"{ims.recorded} of {ims.expected}",
        "baseline": ims.baseline,
        "shift (x, y), mm": ", ".join(f"{v:.3f}" for v in s["shift_mm"]),
        "fitted scale per strip (dR/R per strain)": ", ".join(_fmt(v) for v in s["scale"]),
        "fitted offset per strip (dR/R)": ", ".join(_fmt(v) for v in s["offset"]),
        "correlation per strip": ", ".join(_fmt(v) for v in s["correlation"]),
        "correlation, all strips": f"{s['overall_correlation']:.3f}",
        "residual rms (dR/R)": f"{s['residual_rms']:.3g}",
        "peaks matched": f"{s['peaks_matched']} of {s['peaks_predicted']} predicted",
        "peak position error mean / max, mm": (
            _fmt(s["peak_error_mm_mean"]) + " / " + _fmt(s["peak_error_mm_max"])
        ),
    }
    if cmp_.fit is not None:
        f = s["fit"]

        def pm(d: dict, fmt: str = ".3g") -> str:
            if not d["constrained"] or d["sigma"] is None:
                return f"{d['value']:{fmt}} (not constrained by this scan)"
            return f"{d['value']:{fmt}} +/- {d['sigma']:.2g}"

        rows |= {
            "fitted: plate offset (x, y), mm": ", ".join(pm(v) for v in f["plate_offset_mm"]),
            "fitted: plate rotation, deg": pm(f["plate_rotation_deg"]),
            "fitted: contact zero (deeper than commanded), mm": pm(f["contact_zero_mm"]),
            "fitted: compliance (phi)": pm(f["compliance"]),
            "fitted: effective gauge factor per strip (at the scan's start)": ", ".join(
                pm(g) for g in f["gauge_factor"]
            ),
            "fitted: conditioning per strip (share of that gain lost by the scan's end)": ", ".join(
                pm(g) for g in f.get("conditioning", [])
            )
            or "-",
            "fitted: dot heights, mm": ", ".join(pm(h) for h in f["dot_heights_mm"]) or "-",
            "fitted: what this scan cannot tell apart": "; ".join(
                ", ".join(g) for g in f.get("entangled", [])
            )
            or "-",
            "fitted: correlation, all strips": f"{f['correlation']:.4f}",
            "fitted: residual rms (dR/R)": f"{f['residual_rms']:.3g}",
        }
    return rows


def _measured(measured: dict) -> str:
    """Fitted prediction beside the measurement per strip, the residuals, the numbers."""
    ims, cmp_ = measured["images"], measured["comparison"]
    m = ims.main
    x0, x1, y0, y1 = ims.extent
    h = ims.pitch
    box = (x0 - h / 2, x1 + h / 2, y0 - h / 2, y1 + h / 2)
    n = m.shape[0]
    fit = cmp_.fit
    fitted = fit.fitted if fit is not None else cmp_.fitted
    lo = float(np.nanmin([np.nanmin(m), np.nanmin(fitted)]))
    hi = float(np.nanmax([np.nanmax(m), np.nanmax(fitted)]))

    def marks(ax, k: int, said: str = "white") -> None:
        if fit is not None and k < len(fit.strip_offsets):
            off = fit.strip_offsets[k]
            _dots_on(ax, fit.dots, off, box, "+", said)
            _dots_on(ax, fit.fitted_dots, off, box, "x", "tab:red")

    def axes_labels(ax, title: str, k: int) -> None:
        ax.set_title(title)
        ax.set_xlabel("x (mm)")
        _ylabel(ax, k, 2)

    # predicted (fitted) and measured side by side, one strip a row, on one scale
    fig, axes, cax = _scan_grid(2 * n, 2, box)
    for k in range(n):
        for j, (img, lab) in enumerate(((fitted[k], "predicted, fitted"), (m[k], "measured"))):
            ax = axes[2 * k + j]
            im = ax.imshow(
                img, origin="lower", extent=box, vmin=lo, vmax=hi, aspect="auto", gid="scan-image"
            )
            marks(ax, k)
            axes_labels(ax, f"strip {k + 1}: {lab}", j)
    fig.colorbar(im, cax=cax, label="dR/R")
    # the residuals, two strips a row, on one scale centred on zero
    res = m - fitted
    r = float(np.nanmax(np.abs(res))) if np.isfinite(res).any() else 0.0
    rfig, raxes, rcax = _scan_grid(n, 2, box)
    for k, ax in enumerate(raxes):
        im = ax.imshow(
            res[k],
            origin="lower",
            extent=box,
            vmin=-(r or 1.0),
            vmax=r or 1.0,
            cmap="RdBu_r",
            aspect="auto",
            gid="scan-image",
        )
        marks(ax, k, "black")  # (on white where the fit leaves nothing)
        axes_labels(ax, f"strip {k + 1}: residual", k)
    rfig.colorbar(im, cax=rcax, label="measured - predicted (dR/R)")
    rows = _measured_rows(measured)
    return (
        _img(fig, "measured against predicted")
        + _img(rfig, "residuals")
        + _table(rows.items(), ("comparison", "value"))
        + (
            '<p class="note">On the images, + marks the dots where the plate was said to be, x '
            "where the fit puts them. The prediction is shifted (sub-pixel, all strips together) "
            "to the best correlation, then fitted per strip as scale x strain + offset: the scale"
            " is the effective gauge factor, the offset the unknown initial offset. Peaks are the"
            " centroids of the regions above half the maximum; each predicted one is matched to "
            "the nearest measured one within 2 pixels. A strip no feature reaches has no "
            "correlation (-). The fit (rows 'fitted') then predicts the image again with the "
            "plate moved and turned, touches deeper or shallower, the rig giving, and each "
            "scanned dot of its own height, and takes the gauge factor and offset per strip: the "
            "images show that fitted prediction, and the residual is what the model leaves out; "
            "uncertainties are one standard deviation.</p>"
        )
    )


def _target(pred) -> str:
    return pred.design.target.describe()


def _distractors(pred) -> str:
    return " and ".join(d.describe() for d in pred.design.distractors) or "the distractors"


def _depth_text(d) -> str:
    """What the depth curve says, only where its numbers say it."""
    a2, b2, c2 = d.coefficients
    fit = f"Peak strain = {a2:.4g} y² + {b2:.4g} y + {c2:.4g} (R² = {d.r_squared:.5f})"
    lo, hi = float(d.peak_strain.min()), float(d.peak_strain.max())
    if hi <= 0:
        return f"{fit}: no strain at any of these depths."
    if hi - lo <= 0.02 * hi:
        return (
            f"{fit}: the peak strain does not depend on the depth here (within 2 % from "
            f"{d.y_max.min():g} to {d.y_max.max():g} mm): the finger rests on the feature "
            "the same way at every depth."
        )
    rising = bool(np.all(np.diff(d.peak_strain) >= -1e-12))
    slope_lo = 2 * a2 * d.y_max.min() + b2
    slope_hi = 2 * a2 * d.y_max.max() + b2
    if rising and a2 > 0 and slope_hi > 1.5 * max(slope_lo, 0.0) and d.r_squared > 0.99:
        return f"{fit}: deeper contact amplifies the signal nonlinearly (steeper with depth)."
    if rising:
        return f"{fit}: the signal grows with the depth of contact."
    return f"{fit}: the signal does not grow steadily with depth (see the points)."


def _touch_text(t) -> str:
    """What the touch depth study says, only where its numbers say it.

    The SI's question: does a shallower touch lose the ghost?
    """
    k_lo, k_hi = int(np.argmin(t.depths)), int(np.argmax(t.depths))
    if float(t.ghost.max()) <= 0:
        return (
            "No ghost at any of these touch depths: nothing strains the membrane beside "
            "the sensing groove."
        )
    r = t.ratio
    lo, hi = r[k_lo], r[k_hi]
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return "The ghost is there while the primary vanishes at some depths (see the table)."
    shallow = f"{t.depths[k_lo]:g} mm"
    deep = f"{t.depths[k_hi]:g} mm"
    if lo < 0.9 * hi:
        verdict = "a shallower touch lowers the ghost against the primary"
    elif lo > 1.1 * hi:
        verdict = "a shallower touch does not lose the ghost: it grows against the primary"
    else:
        verdict = "the touch depth changes the ghost against the primary by less than 10 %"
    text = f"Ghost over primary: {lo:.2f} at {shallow}, {hi:.2f} at {deep}: {verdict}."
    if t.lowest < -1e-9:
        text += (
            f" These depths count from the finger's lowest point, {-t.lowest:.3g} mm below its "
            "bottom (where a touch first meets the target); the scan image's from its bottom."
        )
    return text


def _selectivity_text(s) -> str:
    """Which feature size this finger answers to most, from its own section."""
    if float(s.peak_strain.max()) <= 0:
        return "None of these caps strains the membrane on this finger."
    k = int(np.argmax(s.peak_strain))
    return (
        f"On this finger's section the {s.widths[k]:g} mm cap strains the membrane most "
        f"({s.peak_strain[k]:.3g})."
    )


def _summary(pred, measured: dict | None = None) -> str:
    """What this finger sees, in a few lines, each from this prediction's numbers.

    And what was measured, when a scan was compared; each number written as the page
    writes it elsewhere: one number for one quantity.
    """
    items = []
    peak_x, peak = _peak(pred)
    if peak <= 0:
        items.append(f"The target ({_target(pred)}) does not strain the membrane anywhere.")
    else:
        g = pred.ghosts
        where = [
            x for x, h in zip(g.positions, g.heights, strict=True) if _strain(h) == _strain(peak)
        ]
        where = " and ".join(_pos(x) for x in where) or _pos(peak_x)
        items.append(
            f"The target ({_target(pred)}) gives its peak strain, {_strain(peak)} (dR/R "
            f"{peak * pred.design.membrane.gauge_factor:.3g}), with it at x = {where} mm "
            f"across the finger; {_ghost_note(pred)}."
        )
    for name, v in pred.distractor_peaks.items():
        if v <= 0:
            items.append(f"A {name} does not strain the membrane: it is filtered out.")
        else:
            ratio = peak / v
            verdict = "filtered out" if ratio >= 3 else "not told apart well"
            items.append(
                f"A {name} peaks at {_strain(v)}: the target is {ratio:.3g} times stronger "
                f"({verdict})."
            )
    items.append(_depth_text(pred.depth))
    levels = sorted({lv for r in pred.methods for lv in r.get("levels", {})})
    methods = sorted({m for r in pred.methods for m in r["methods"] if m != "none"})
    items.append(
        f"Answered by the membrane model {', '.join(levels) or pred.level} with the "
        f"{', '.join(methods)} method(s); the largest error bound "
        f"{max(r['max_error_bound'] for r in pred.methods):.2g} (strain)."
    )
    if measured is not None:
        items.append(_measured_sentence(measured))
    body = "".join(f"<li>{html.escape(t)}</li>" for t in items)
    return f'<section id="summary"><h2>Summary</h2><ul>{body}</ul></section>'


def _measured_sentence(measured: dict) -> str:
    """The measurement in one line, in the measured section's own words and numbers."""
    r = _measured_rows(measured)
    text = (
        f"Measured: {r['source']}, {r['touches (or lines) recorded']} touches (or lines) "
        f"recorded; the prediction, aligned, correlates {r['correlation, all strips']} with "
        f"it over all strips"
    )
    if "fitted: correlation, all strips" in r:
        text += (
            f", {r['fitted: correlation, all strips']} once fitted (residual rms "
            f"{r['fitted: residual rms (dR/R)']} dR/R)"
        )
    return text + f"; peaks matched: {r['peaks matched']} (see Measured vs predicted)."
