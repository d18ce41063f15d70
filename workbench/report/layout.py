"""Fixed margins for the report's figures, computed from the extents of their labels.

Constrained layout measures a figure by drawing it (twice per layout, and
``savefig`` lays a figure out in a draw of its own before the real one): most
of a report figure's drawing time went to it.  The labels of a report figure
are known before it is drawn: the tick labels are the locator's and the
formatter's strings (or the fixed category names), the axis labels and titles
are set.  :func:`fit_margins` measures those strings with matplotlib's own
text layout (a :class:`~matplotlib.text.Text` of the same font, size and
rotation, at the resolutions of :data:`MEASURE_DPI`) and sets the grid's margins
and gaps so that every label lies inside the figure and clear of the
neighbouring axes; nothing is drawn.

:func:`fixed_title` sets an axes title at its usual place (``pad`` points over
the axes) with its position fixed: matplotlib otherwise looks, at every draw,
for tick labels on the axes' top (measuring the y axis' ticks to do so),
where the report's figures have none.  :func:`log_ticks` labels a log axis
in plain numbers and draws its unlabelled minor ticks as two collections
rather than as a tick object each.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Annotation, Text
from matplotlib.ticker import NullFormatter, NullLocator

__all__ = ["MEASURE_DPI", "MINOR_DECADES_MAX", "PAD_PT", "fit_margins", "fixed_title", "legend_height_pt", "log_ticks",
           "text_extent_pt"]

#: Space kept between a label and the figure's edge or a neighbouring axes' labels, points.
PAD_PT = 4.0

#: Resolutions text is measured at, dpi: the PNGs' (:data:`workbench.report.render.PNG_DPI`) and matplotlib's
#: default (a figure drawn on a screen or in a test).  Hinting makes small text a few per cent wider at one
#: resolution than at another; the wider is kept.
MEASURE_DPI = (90, 100)

_CANVASES: dict = {}


def _canvas(dpi: int):
    if dpi not in _CANVASES:
        _CANVASES[dpi] = FigureCanvasAgg(Figure(figsize=(1, 1), dpi=dpi))
    return _CANVASES[dpi]


@functools.lru_cache(maxsize=8192)
def _extent(text: str, font, rotation: float) -> tuple[float, float]:
    w = h = 0.0
    for dpi in MEASURE_DPI:
        canvas = _canvas(dpi)
        t = Text(0.0, 0.0, text, fontproperties=font, rotation=rotation)
        t.set_figure(canvas.figure)
        box = t.get_window_extent(canvas.get_renderer())
        w, h = max(w, 72.0 * box.width / dpi), max(h, 72.0 * box.height / dpi)
    return w, h


def text_extent_pt(text: str, like: Text | None = None, fontsize: float | None = None,
                   rotation: float | None = None) -> tuple[float, float]:
    """Width and height (points) of the axis-aligned box of ``text`` drawn as ``like`` draws its text.

    Parameters
    ----------
    text : str
    like : matplotlib.text.Text, optional
        A text whose font (family, size, weight) and rotation are used; the rc defaults without one.
    fontsize, rotation : float, optional
        Override ``like``'s.

    Returns
    -------
    (float, float)
        ``(0, 0)`` for an empty text.
    """
    if not text:
        return 0.0, 0.0
    font = (like.get_fontproperties() if like is not None else Text().get_fontproperties()).copy()
    if fontsize is not None:
        font.set_size(fontsize)
    angle = float(rotation if rotation is not None else (like.get_rotation() if like is not None else 0.0))
    return _extent(text, font, angle)


def fixed_title(ax, label: str, **kwargs) -> Text:
    """``ax.set_title(label, **kwargs)`` at its usual height (``y=1``), fixed: not moved at draw time."""
    return ax.set_title(label, y=1.0, **kwargs)


def legend_height_pt(fig, legend) -> float:
    """Height (points) a figure legend at the figure's bottom takes, its border pad to the edge included."""
    renderer = FigureCanvasAgg(fig).get_renderer()  # the figure's canvas: savefig draws on Agg anyway
    box = legend.get_window_extent(renderer)
    return 72.0 * float(box.y1 - fig.bbox.y0) / fig.dpi


def _tick_labels(axis, which: str):
    """(a label Text, [strings], [axes-fraction positions]) of the tick labels ``axis`` will draw.

    The labels' font and rotation are the first tick's (``set_ticks(..., labels, **kwargs)`` gives every tick
    the same); a side whose labels are off (``label1On``, as ``sharex``/``sharey`` turn the inner ones off) has none.
    """
    group = axis.major if which == "major" else axis.minor
    kw = axis._major_tick_kw if which == "major" else axis._minor_tick_kw
    if isinstance(group.locator, NullLocator) or isinstance(group.formatter, NullFormatter):
        return None, [], []
    if not kw.get("label1On", True):
        return None, [], []
    ticks = axis.majorTicks if which == "major" else axis.minorTicks
    like = ticks[0].label1
    if not like.get_visible():
        return None, [], []
    locs = np.asarray(group.locator(), dtype=float)
    strings = list(group.formatter.format_ticks(locs))  # as _update_ticks labels them at draw time
    lo, hi = sorted(axis.get_view_interval())
    transform = axis.get_transform()
    t_lo, t_hi = transform.transform([lo, hi])
    if not (np.isfinite([t_lo, t_hi]).all() and t_hi > t_lo) or not len(locs):
        return like, [], []
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = (transform.transform(locs) - t_lo) / (t_hi - t_lo)
    keep = [i for i, s in enumerate(strings) if s and np.isfinite(frac[i]) and -1e-9 <= frac[i] <= 1 + 1e-9]
    return like, [strings[i] for i in keep], [float(frac[i]) for i in keep]


def _tick_room_pt(axis, which: str) -> float:
    ticks = axis.majorTicks if which == "major" else axis.minorTicks
    tick = ticks[0]
    return float(tick.get_tick_padding() + tick.get_pad())


def _text_box_pt(ax, t, width_pt: float, height_pt: float):
    """(x0, y0, x1, y1), points from the axes' lower left corner, of a text of the axes (None: not drawn there)."""
    if not t.get_visible() or not t.get_text() or t.get_wrap():
        return None
    if isinstance(t, Annotation):
        if t.xycoords != "data" or t.anncoords != "offset points":
            return None
        xy = t.xy
        dx, dy = t.get_position()  # the offset, points
    else:
        xy, (dx, dy) = t.get_position(), (0.0, 0.0)
    if t.get_transform() is ax.transAxes:
        fx, fy = xy
    elif isinstance(t, Annotation) or t.get_transform() is ax.transData:
        fx, fy = (ax.transScale + ax.transLimits).transform([xy])[0]
    else:
        return None
    inside = -1e-6 <= fx <= 1 + 1e-6 and -1e-6 <= fy <= 1 + 1e-6
    if isinstance(t, Annotation) and t.get_annotation_clip() is not False and not inside:
        return None  # annotation_clip: not drawn when its point is outside the axes
    w, h = text_extent_pt(t.get_text(), t)
    x, y = fx * width_pt + dx, fy * height_pt + dy
    ha, va = t.get_horizontalalignment(), t.get_verticalalignment()
    x0 = x - w if ha == "right" else (x - w / 2 if ha == "center" else x)
    y0 = y - h if va == "top" else (y - h / 2 if va in ("center", "center_baseline") else y - 0.25 * h)
    return x0, y0, x0 + w, y0 + h


def _needs_pt(ax, width_pt: float, height_pt: float) -> dict:
    """The room (points) the axes' labels take beyond each side of the axes, for an axes of that size."""
    need = {"left": 0.0, "right": 0.0, "bottom": 0.0, "top": 0.0}
    # x tick labels, below the axes
    below = 0.0
    for which in ("major", "minor"):
        like, strings, fracs = _tick_labels(ax.xaxis, which)
        if not strings:
            continue
        room = _tick_room_pt(ax.xaxis, which)
        ha = like.get_horizontalalignment()
        for s, f in zip(strings, fracs):
            w, h = text_extent_pt(s, like)
            below = max(below, room + h)
            x = f * width_pt
            x0, x1 = (x - w, x) if ha == "right" else ((x, x + w) if ha == "left" else (x - w / 2, x + w / 2))
            need["left"] = max(need["left"], -x0)
            need["right"] = max(need["right"], x1 - width_pt)
    if ax.xaxis.label.get_visible() and ax.xaxis.label.get_text():
        _, h = text_extent_pt(ax.xaxis.label.get_text(), ax.xaxis.label)
        below += ax.xaxis.labelpad + h if below else ax.xaxis.labelpad + h + _tick_room_pt(ax.xaxis, "major")
    need["bottom"] = max(need["bottom"], below)
    # y tick labels, left of the axes
    left = 0.0
    for which in ("major", "minor"):
        like, strings, fracs = _tick_labels(ax.yaxis, which)
        if not strings:
            continue
        room = _tick_room_pt(ax.yaxis, which)
        for s, f in zip(strings, fracs):
            w, h = text_extent_pt(s, like)
            left = max(left, room + w)
            y = f * height_pt
            need["top"] = max(need["top"], y + h / 2 - height_pt)
            need["bottom"] = max(need["bottom"], h / 2 - y)
    offset = ax.yaxis.major.formatter.get_offset() if hasattr(ax.yaxis.major.formatter, "get_offset") else ""
    if offset:
        need["top"] = max(need["top"], text_extent_pt(offset, ax.yaxis.offsetText)[1] + 2.0)
    if ax.yaxis.label.get_visible() and ax.yaxis.label.get_text():
        w, _ = text_extent_pt(ax.yaxis.label.get_text(), ax.yaxis.label)
        left += ax.yaxis.labelpad + w if left else ax.yaxis.labelpad + w + _tick_room_pt(ax.yaxis, "major")
    need["left"] = max(need["left"], left)
    # texts beyond the axes (a line's name at its end, a point's beside it)
    for t in ax.texts:
        box = _text_box_pt(ax, t, width_pt, height_pt)
        if box is not None:
            x0, y0, x1, y1 = box
            need["left"] = max(need["left"], -x0)
            need["right"] = max(need["right"], x1 - width_pt)
            need["bottom"] = max(need["bottom"], -y0)
            need["top"] = max(need["top"], y1 - height_pt)
    # the title, over the axes
    if ax.title.get_text():
        w, h = text_extent_pt(ax.title.get_text(), ax.title)
        need["left"] = max(need["left"], (w - width_pt) / 2)  # a title wider than its axes, centred on it
        need["right"] = max(need["right"], (w - width_pt) / 2)
        pad_pt = ax.titleOffsetTrans.get_matrix()[1, 2] * 72.0 / ax.get_figure(root=True).dpi
        need["top"] = max(need["top"], pad_pt + h)
    return need


def fit_margins(fig, axes, pad_pt: float = PAD_PT, suptitle_gap_pt: float = 2.0, bottom_extra_pt: float = 0.0):
    """Set the margins and gaps of the grid the axes sit on so that their labels fit, without drawing.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    axes : array_like of matplotlib.axes.Axes
        The axes of one grid (``fig.subplots``), shape ``(nrows, ncols)`` (or anything that reshapes to it:
        the grid's shape is read from the first axes' subplot spec).
    pad_pt : float
        Room between a label and the figure's edge or the labels of a neighbouring axes.
    suptitle_gap_pt : float
        Room between the figure's suptitle and what is under it.
    bottom_extra_pt : float
        Room kept at the figure's bottom for something drawn there (a figure legend).

    Returns
    -------
    matplotlib.figure.Figure
        ``fig``; laid out by constrained layout instead (as before fixed margins) when the labels leave the
        axes no room at the figure's size (many panels side by side).

    Notes
    -----
    Call it after everything that sets labels, limits, scales and tick locators: it reads them.  The number
    of ticks a locator gives can depend on the axes' size, so the margins are computed again at the new size
    until they stay the same (at most four times).
    """
    flat = list(np.asarray(axes, dtype=object).ravel())
    spec = flat[0].get_subplotspec()
    gs = spec.get_gridspec()
    nrows, ncols = gs.get_geometry()
    w_in, h_in = fig.get_size_inches()
    w_pt, h_pt = 72.0 * w_in, 72.0 * h_in
    top_pt = 0.0
    if fig._suptitle is not None and fig._suptitle.get_text():
        _, h = text_extent_pt(fig._suptitle.get_text(), fig._suptitle)
        top_pt = (1.0 - fig._suptitle.get_position()[1]) * h_pt + h + suptitle_gap_pt
    cells = {}
    for ax in flat:
        ss = ax.get_subplotspec()
        cells[ax] = (ss.rowspan, ss.colspan)
    best = None
    for _ in range(4):
        pos = [ax.get_position() for ax in flat]
        needs = {ax: _needs_pt(ax, p.width * w_pt, p.height * h_pt) for ax, p in zip(flat, pos)}
        left = np.zeros(ncols)
        right = np.zeros(ncols)
        bottom = np.zeros(nrows)
        top = np.zeros(nrows)
        for ax, n in needs.items():
            rows, cols = cells[ax]
            left[cols.start] = max(left[cols.start], n["left"])
            right[cols.stop - 1] = max(right[cols.stop - 1], n["right"])
            top[rows.start] = max(top[rows.start], n["top"])
            bottom[rows.stop - 1] = max(bottom[rows.stop - 1], n["bottom"])
        margins = (left[0] + pad_pt, right[-1] + pad_pt, bottom[-1] + pad_pt + bottom_extra_pt,
                   max(top[0] + pad_pt, top_pt + top[0]),
                   max([right[j] + left[j + 1] + pad_pt for j in range(ncols - 1)], default=0.0),
                   max([bottom[i] + top[i + 1] + pad_pt for i in range(nrows - 1)], default=0.0))
        if best is not None:
            margins = tuple(max(a, b) for a, b in zip(margins, best))
        l_pt, r_pt, b_pt, t_pt, wgap, hgap = margins
        ax_w = (w_pt - l_pt - r_pt - (ncols - 1) * wgap) / ncols
        ax_h = (h_pt - b_pt - t_pt - (nrows - 1) * hgap) / nrows
        if ax_w <= 0 or ax_h <= 0:  # too many panels for the figure's size: let matplotlib squeeze them
            fig.set_layout_engine("constrained")
            return fig
        gs.update(left=l_pt / w_pt, right=1.0 - r_pt / w_pt, bottom=b_pt / h_pt, top=1.0 - t_pt / h_pt,
                  wspace=wgap / ax_w if ncols > 1 else None, hspace=hgap / ax_h if nrows > 1 else None)
        for ax in flat:  # GridSpec.update moves only pyplot's figures' axes
            ax._set_position(ax.get_subplotspec().get_position(fig))
        if best is not None and all(math.isclose(a, b, abs_tol=0.01) for a, b in zip(margins, best)):
            break
        best = margins
    return fig


#: A log axis spanning this many decades or more has no minor ticks: its decades' grid is dense enough.
MINOR_DECADES_MAX = 4.0

_MINOR_GID = "workbench-minor-{}"


def log_ticks(ax, axis: str = "x") -> None:
    """Plain log tick labels (:func:`workbench.naming.plain_log_ticks`), the unlabelled minor ticks drawn cheaply.

    matplotlib makes each tick an object of five artists (two marks, a grid line, two labels), measured and
    drawn one by one.  Here the minor ticks that carry a label (2 and 5 of each decade, when the axis spans
    under 2.5 decades) stay ticks; the others (3, 4, 6, 7, 8, 9, or all eight) are drawn as two collections
    per axes, their marks and, when the axis' minor grid is on, their grid lines, in the style the ticks
    had (:rc:`xtick.minor.size`, width, colour; the grid's colour, width, style and alpha).  An axis spanning
    :data:`MINOR_DECADES_MAX` decades or more has no minor ticks.  Every axes sharing the axis gets them.

    Call it after the axis' limits are final and after ``ax.grid`` (it reads both).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    axis : {"x", "y"}
    """
    import matplotlib as mpl
    from matplotlib.collections import LineCollection, PathCollection
    from matplotlib.path import Path
    from matplotlib.ticker import LogLocator

    from workbench.naming import plain_log_ticks

    plain_log_ticks(ax, axis)
    target = ax.xaxis if axis == "x" else ax.yaxis
    lo, hi = sorted(ax.get_xlim() if axis == "x" else ax.get_ylim())
    if not (lo > 0 and hi > lo and math.isfinite(hi)):
        return
    span = math.log10(hi / lo)
    labelled = (2, 5) if span < 2.5 else ()
    target.set_minor_locator(LogLocator(base=10.0, subs=labelled) if labelled else NullLocator())
    if span >= MINOR_DECADES_MAX:
        return
    decades = np.arange(math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1)
    subs = np.array([m for m in range(2, 10) if m not in labelled], dtype=float)
    locs = (subs[None, :] * 10.0 ** decades[:, None]).ravel()
    locs = locs[(locs >= lo * (1 - 1e-12)) & (locs <= hi * (1 + 1e-12))]
    kw = target._minor_tick_kw
    grid_on = bool(kw.get("gridOn", False))
    size = mpl.rcParams[f"{axis}tick.minor.size"]
    width = mpl.rcParams[f"{axis}tick.minor.width"]
    colour = mpl.rcParams[f"{axis}tick.color"]
    mark = Path([[0.0, 0.0], [0.0, -1.0]] if axis == "x" else [[0.0, 0.0], [-1.0, 0.0]])
    shared = (ax.get_shared_x_axes() if axis == "x" else ax.get_shared_y_axes()).get_siblings(ax)
    for other in shared:
        if any(c.get_gid() == _MINOR_GID.format(axis) for c in other.collections):
            continue
        where = other.get_xaxis_transform() if axis == "x" else other.get_yaxis_transform()
        at = np.column_stack([locs, np.zeros_like(locs)] if axis == "x" else [np.zeros_like(locs), locs])
        marks = PathCollection([mark], sizes=[size ** 2], offsets=at, offset_transform=where,
                               facecolors="none", edgecolors=colour, linewidths=width, clip_on=False, zorder=2.5)
        marks.set_transform(mpl.transforms.IdentityTransform())
        marks.set_gid(_MINOR_GID.format(axis))
        other.add_collection(marks, autolim=False)
        if grid_on:
            seg = (np.stack([np.column_stack([locs, np.zeros_like(locs)]), np.column_stack([locs, np.ones_like(locs)])],
                            axis=1) if axis == "x" else
                   np.stack([np.column_stack([np.zeros_like(locs), locs]), np.column_stack([np.ones_like(locs), locs])],
                            axis=1))
            other_kw = (other.xaxis if axis == "x" else other.yaxis)._minor_tick_kw
            lines = LineCollection(seg, transform=where, colors=other_kw.get("grid_color", mpl.rcParams["grid.color"]),
                                   linewidths=other_kw.get("grid_linewidth", mpl.rcParams["grid.linewidth"]),
                                   linestyles=other_kw.get("grid_linestyle", mpl.rcParams["grid.linestyle"]),
                                   alpha=other_kw.get("grid_alpha", mpl.rcParams["grid.alpha"]), zorder=1.5)
            other.add_collection(lines, autolim=False)
