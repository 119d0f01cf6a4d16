"""Plot chrome and figure output shared by every notebook.

Nothing here changes matplotlib's state on import: call :func:`use_style` once
at the top of a notebook.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import matplotlib as mpl
import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import matplotlib.tri as mtri
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike
from scipy.spatial import Delaunay

from .methods import colors as method_colors
from .paths import figure_path, relative

#: Colours used consistently across the workbook (the paper's Fig. 3/4 colours
#: where it has them: blue for applied/rigid, red for estimated/flexible,
#: green for deformation amplitude). Each estimator's colour comes from the
#: method registry (:data:`wcme.methods.METHODS`); ``huber`` and ``tukey`` are
#: short names of the two IRLS methods' colours.
COLORS = {
    "applied": "tab:blue",
    "estimated": "tab:red",
    "rigid": "tab:blue",
    "flexible": "tab:red",
    "deformation": "tab:green",
    **method_colors(),
    "huber": method_colors(["irls_huber"])["irls_huber"],
    "tukey": method_colors(["irls_tukey"])["irls_tukey"],
}

_STYLE = {
    "figure.figsize": (7.0, 4.0),
    "figure.dpi": 100,
    "savefig.dpi": 120,
    "savefig.bbox": "tight",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "font.size": 10,
    "image.cmap": "coolwarm",
}


def use_style() -> None:
    """Apply the workbook's plot style (call once at the top of a notebook)."""
    mpl.rcParams.update(_STYLE)


def decorate(
    ax: Axes | None = None,
    *,
    title: str | None = None,
    xlabel: str | None = None,
    ylabel: str | None = None,
    legend: bool | None = None,
    **kwargs,
) -> Axes:
    """Set the labels, title and legend of ``ax`` in one call.

    Parameters
    ----------
    ax : matplotlib Axes, optional
        Defaults to the current axes.
    title, xlabel, ylabel : str, optional
    legend : bool, optional
        Draw a legend; by default one is drawn when any artist has a label.
    **kwargs
        Passed to ``ax.set`` (``xlim``, ``ylim``, ``yscale`` ...).
    """
    ax = plt.gca() if ax is None else ax
    if title is not None:
        ax.set_title(title)
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    if kwargs:
        ax.set(**kwargs)
    handles, _ = ax.get_legend_handles_labels()
    if legend or (legend is None and handles):
        ax.legend()
    return ax


#: Formats :func:`savefig` writes: a PNG for the notebooks and the book, and an
#: SVG (vector, scales without loss) for papers and slides.
FORMATS = (".png", ".svg")

#: Fixed salt for the ids matplotlib writes into SVG files (by default random),
#: so that regenerating an unchanged figure gives an unchanged file.
SVG_HASH_SALT = "wcme"


def savefig(name: str, fig: Figure | None = None) -> None:
    """Save ``fig`` (default: the current figure) as ``figures/<name>.png`` and ``figures/<name>.svg``.

    Neither file carries a timestamp or a machine path (the SVG's element ids
    use the fixed :data:`SVG_HASH_SALT`), so regenerating an unchanged figure
    gives unchanged files. Prints the files written, relative to the
    repository, and returns None, so a cell ending on this call shows no
    path of this machine.

    Parameters
    ----------
    name : str
        File stem, conventionally the notebook's stem.
    fig : matplotlib Figure, optional
        Defaults to the current figure.
    """
    fig = plt.gcf() if fig is None else fig
    written = []
    for suffix in FORMATS:
        path = figure_path(name, suffix)
        metadata = {"Software": None} if suffix == ".png" else {"Date": None}
        with mpl.rc_context({"svg.hashsalt": SVG_HASH_SALT}):
            fig.savefig(path, metadata=metadata)
        written.append(relative(path))
    print(f"saved {written[0]} (vector: {', '.join(written[1:])})")


#: Meshes with more triangles than this are rasterised inside vector files by :func:`draw_mesh`.
RASTERIZE_ABOVE = 500


def draw_mesh(
    ax: Axes,
    vertices: ArrayLike,
    faces: ArrayLike,
    values: ArrayLike | None = None,
    *,
    axes: tuple[int, int] = (0, 1),
    cmap: str = "coolwarm",
    vmin: float | None = None,
    vmax: float | None = None,
    edgecolor: str | None = None,
    color: str = "0.8",
    shading: str = "gouraud",
    rasterized: bool | None = None,
) -> Artist:
    """Draw a triangle mesh in a 2-D projection, optionally coloured per vertex.

    Parameters
    ----------
    ax : matplotlib Axes (2-D)
    vertices : (N, 3) array, metres
    faces : (M, 3) int array
    values : (N,) array, optional
        Per-vertex values to colour by (e.g. a deformation map); without
        them the mesh is drawn in one ``color``.
    axes : pair of int
        Which coordinates to show (default x, y: a frontal view).
    cmap, vmin, vmax : colour mapping of ``values``
    edgecolor : colour of triangle edges, optional
    shading : "gouraud" (smooth) or "flat"
    rasterized : bool, optional
        Draw the triangles (and their edges) as an image inside vector output;
        axes, labels and text stay vector. Default: when the mesh has more than
        :data:`RASTERIZE_ABOVE` triangles (an SVG of a shaded mesh of thousands
        of triangles is otherwise megabytes; a small one is smaller as vectors).

    Returns
    -------
    The artist (pass it to ``plt.colorbar`` when ``values`` are given).
    """
    vertices = np.asarray(vertices, float)
    faces = np.asarray(faces, int)
    first, second = axes
    triangulation = mtri.Triangulation(vertices[:, first], vertices[:, second], faces)
    drawn = []
    if values is None:
        drawn.append(
            ax.tripcolor(
                triangulation, np.zeros(len(vertices)), cmap=mcolors.ListedColormap([color]), shading="flat"
            )
        )
        artist = ax.triplot(triangulation, color=edgecolor or "0.5", lw=0.4)
        drawn.extend(artist)
    else:
        artist = ax.tripcolor(
            triangulation, np.asarray(values, float), cmap=cmap, vmin=vmin, vmax=vmax, shading=shading
        )
        drawn.append(artist)
        if edgecolor is not None:
            drawn.extend(ax.triplot(triangulation, color=edgecolor, lw=0.3))
    if rasterized is None:
        rasterized = len(faces) > RASTERIZE_ABOVE
    for item in drawn:
        item.set_rasterized(rasterized)
    ax.set_aspect("equal")
    return artist


def mark_onsets(
    ax: Axes,
    times: Sequence[float],
    labels: Sequence[str] | None = None,
    *,
    color: str = "0.35",
    label: str = "word onset",
) -> Axes:
    """Dashed vertical lines at ``times`` (e.g. word onsets), optionally labelled at the top.

    Parameters
    ----------
    ax : matplotlib Axes
    times : sequence of float, in the x axis's unit
    labels : sequence of str, optional
        Written just above the axes at each line (e.g. the words).
    color : line colour
    label : str
        Legend entry of the first line (None for none).
    """
    for index, time in enumerate(times):
        ax.axvline(time, color=color, ls="--", lw=0.8, label=label if index == 0 else None)
        if labels is not None:
            ax.text(
                time,
                1.01,
                f" {labels[index]}",
                transform=ax.get_xaxis_transform(),
                fontsize=8,
                color=color,
                ha="left",
                va="bottom",
            )
    return ax


def deformation_axis(
    ax: Axes,
    x: ArrayLike,
    amplitude: ArrayLike,
    *,
    ylabel: str = "deformation amplitude [mm]",
    fill: bool = True,
    alpha: float = 0.2,
    lw: float = 1.5,
) -> Axes:
    """Show a deformation amplitude on a second y axis of ``ax``, in the deformation colour.

    Parameters
    ----------
    ax : matplotlib Axes
        The axes whose x axis the amplitude shares.
    x : (F,) array
        Positions on that x axis (frames or seconds).
    amplitude : (F,) array
        The amplitude, in the unit ``ylabel`` names (e.g. millimetres).
    ylabel : str
        Label of the second axis, coloured like the amplitude.
    fill : bool
        Shade the area under the amplitude (``alpha``); else draw a line (``lw``).
    alpha, lw : float
        Opacity of the shading, width of the line.

    Returns
    -------
    matplotlib Axes
        The second axis (without grid lines, so they do not cross the first's).
    """
    color = COLORS["deformation"]
    twin = ax.twinx()
    if fill:
        twin.fill_between(x, amplitude, color=color, alpha=alpha)
    else:
        twin.plot(x, amplitude, color=color, lw=lw)
    twin.set_ylabel(ylabel, color=color)
    twin.grid(False)
    return twin


def marker_layout_triangles(
    positions: ArrayLike, *, axes: tuple[int, int] = (0, 1), max_edge: float | None = None
) -> np.ndarray:
    """Triangulate a marker layout for drawing: Delaunay on a 2-D projection.

    Parameters
    ----------
    positions : (N, 3) array, metres
        One frame of marker positions (e.g. the reference), no NaN.
    axes : pair of int
        The coordinates of the projection (default x, y: a frontal view of a
        y-up scene).
    max_edge : float, metres, optional
        Drop triangles with a projected edge longer than this (long slivers
        along the hull); by default every Delaunay triangle is kept.

    Returns
    -------
    (M, 3) int array of marker indices.
    """
    positions = np.asarray(positions, float)
    if positions.ndim != 2 or positions.shape[1] != 3 or not np.isfinite(positions).all():
        raise ValueError(f"positions has shape {positions.shape} or holds NaN; pass one finite (N, 3) frame")
    flat = positions[:, list(axes)]
    triangles = Delaunay(flat).simplices
    if max_edge is not None:
        corners = flat[triangles]
        edges = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)
        triangles = triangles[edges <= max_edge]
    return np.asarray(triangles, int)


#: The controls of matplotlib's JavaScript animation drawn with text instead of its
#: Font Awesome icons (which it fetches from a CDN): a page showing an animation
#: then loads nothing from the network.
_ANIMATION_ICONS = {
    "fa fa-minus": "−",
    "fa fa-fast-backward": "⏮",
    "fa fa-step-backward": "◀|",
    "fa fa-play fa-flip-horizontal": "◀",
    "fa fa-pause": "⏸",
    "fa fa-play": "▶",
    "fa fa-step-forward": "|▶",
    "fa fa-fast-forward": "⏭",
    "fa fa-plus": "+",
}


def _stable_id(text: str) -> str:
    import hashlib

    return "wcme" + hashlib.sha256(text.encode()).hexdigest()[:16]


def animation_html(animation, *, dpi: float = 72, embed_limit_mb: float = 20.0) -> str:
    """A matplotlib animation as self-contained HTML: a slider, play buttons and the frames as PNG.

    The page needs no kernel and no network: it is ``animation.to_jshtml()``
    with the stylesheet it would fetch from a CDN removed (the buttons show
    text symbols instead of icons) and its random element ids replaced by ids
    derived from the frames, so an unchanged animation gives unchanged HTML.
    The figure is closed afterwards.

    Parameters
    ----------
    animation : matplotlib.animation.Animation
    dpi : float
        Resolution of the frames (dots per inch; 72 keeps a 9-inch figure at 650 pixels).
    embed_limit_mb : float
        Largest size of the embedded frames, megabytes (matplotlib's default is 20).
    """
    import re

    with mpl.rc_context({"animation.embed_limit": embed_limit_mb, "savefig.dpi": dpi}):
        text = animation.to_jshtml(default_mode="once")
    plt.close(animation._fig)
    text = text.replace("\\\n", "")  # one line per frame: join the string's line continuations
    text = re.sub(r"<link[^>]*font-awesome[^>]*>", "", text)
    for icon, symbol in _ANIMATION_ICONS.items():
        text = text.replace(f'<i class="{icon}"></i>', symbol)
    for random_id in set(re.findall(r"_anim_img([0-9a-f]{32})", text)):
        text = text.replace(random_id, _stable_id(text.replace(random_id, "")))
    return text


def png_bytes(fig: Figure, *, dpi: float = 80) -> bytes:
    """``fig`` rendered as PNG (no metadata), and closed."""
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()


def image_slider(images: dict, controls: Sequence[tuple[str, Sequence]], *, title: str = "") -> str:
    """Self-contained HTML: one slider per control, showing the precomputed image of the chosen values.

    Parameters
    ----------
    images : dict
        ``{(value of control 1, value of control 2, ...): PNG bytes}``, one image
        for every combination of the controls' values.
    controls : sequence of (label, values)
        The sliders, in the order of the keys' entries, each with its values.
    title : str
        Shown above the sliders.

    Returns
    -------
    str
        HTML with the images as data URIs and a few lines of JavaScript; it
        needs no kernel and no network.
    """
    import base64
    import html
    import json

    controls = [(str(label), list(values)) for label, values in controls]
    expected = set(itertools.product(*(values for _, values in controls)))
    if set(images) != expected:
        raise ValueError(
            f"image_slider needs one image per combination of the controls' values "
            f"({len(expected)}); got {len(images)} with other keys"
        )
    sources = {
        ",".join(str(values.index(v)) for v, (_, values) in zip(key, controls)): "data:image/png;base64,"
        + base64.b64encode(data).decode()
        for key, data in images.items()
    }
    first = ",".join("0" for _ in controls)
    root = _stable_id(json.dumps(sources, sort_keys=True))
    sliders = "".join(
        f'<label style="margin-right:2em">{html.escape(label)} '
        f'<input type="range" class="wcme-slider-input" min="0" max="{len(values) - 1}" step="1" value="0"> '
        f'<output class="wcme-slider-value">{html.escape(str(values[0]))}</output></label>'
        for label, values in controls
    )
    labels = json.dumps([[str(v) for v in values] for _, values in controls])
    return (
        f'<div class="wcme-slider" id="{root}">'
        + (f"<p><strong>{html.escape(title)}</strong></p>" if title else "")
        + f"<div>{sliders}</div>"
        + f'<img class="wcme-slider-image" style="max-width:100%" alt="{html.escape(title)}" '
        + f'src="{sources[first]}">'
        + "<script>(function(){"
        + f"var root=document.getElementById('{root}');var sources={json.dumps(sources)};"
        + f"var labels={labels};"
        + "var inputs=root.querySelectorAll('input.wcme-slider-input');"
        + "var outputs=root.querySelectorAll('output.wcme-slider-value');"
        + "var image=root.querySelector('img.wcme-slider-image');"
        + "function show(){var key=[];inputs.forEach(function(input,i){key.push(input.value);"
        + "outputs[i].textContent=labels[i][input.value];});image.src=sources[key.join(',')];}"
        + "inputs.forEach(function(input){input.addEventListener('input',show);});})();</script></div>"
    )


# ---------------------------------------------------------------------------------------------
# Figures of the synthetic test (Fig. 3)


def synthetic_model_figure(sequence) -> Figure:
    """Fig. 3a: the test model from the front (rigid blue, flexible red, the two offset vertices
    starred) and from the side, with the flexible part at its peak deformation.

    Parameters
    ----------
    sequence : wcme.synthetic.SyntheticSequence
    """
    mesh, flexible = sequence.mesh, sequence.flexible
    peak = int(np.argmax(sequence.amplitude))
    vertices = np.asarray(mesh.vertices)
    deformed_shape = vertices + sequence.deformation[peak]
    handles = np.flatnonzero(np.isclose(sequence.displacement[peak], sequence.amplitude[peak]))
    two_colours = mcolors.ListedColormap([COLORS["rigid"], COLORS["flexible"]])
    fig, (front, side) = plt.subplots(1, 2, figsize=(9, 5.5), gridspec_kw=dict(width_ratios=[2, 1.2]))
    draw_mesh(
        front,
        vertices,
        mesh.faces,
        flexible.astype(float),
        cmap=two_colours,
        vmin=0,
        vmax=1,
        edgecolor="white",
        shading="flat",
    )
    front.plot(*vertices[handles, :2].T, "k*", ms=12, label="the two offset vertices")
    decorate(front, title="(a) test model, front", xlabel="x [m]", ylabel="y [m]")
    front.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1))
    for points, label, style in (
        (vertices[~flexible], "rigid (rest shape)", dict(color=COLORS["rigid"])),
        (vertices[flexible], "flexible (rest shape)", dict(color=COLORS["flexible"])),
        (deformed_shape[flexible], "flexible at peak deformation", dict(color="0.4", marker="x")),
    ):
        side.scatter(points[:, 2], points[:, 1], s=4, label=label, **style)
    side.set_aspect("equal")
    decorate(side, title="side", xlabel="z [m]", ylabel="y [m]")
    side.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1))
    fig.suptitle(
        f"Fig. 3a: {len(vertices)} vertices, {len(mesh.faces)} triangles; "
        f"blue rigid ({(~flexible).sum()}), red flexible ({flexible.sum()})"
    )
    fig.tight_layout()
    return fig


def applied_and_estimated_figure(sequence, result) -> Figure:
    """Fig. 3b: applied and estimated rotation per axis, and the absolute errors over the deformation.

    Parameters
    ----------
    sequence : wcme.synthetic.SyntheticSequence
    result : wcme.MotionEstimate
        An estimate of the sequence's motion.
    """
    estimated = result.pose_table()
    errors = sequence.pose_errors(result)
    fig, axes = plt.subplots(
        4, 1, figsize=(9, 8), sharex=True, gridspec_kw=dict(height_ratios=[1, 1, 1, 0.8])
    )
    frame = np.arange(sequence.n_frames)
    for axis, ax in enumerate(axes[:3]):
        name = "xyz"[axis]
        ax.plot(frame, sequence.euler_deg[:, axis], color=COLORS["applied"], lw=2.5, label="applied")
        ax.plot(
            frame, estimated[f"rot {name} [deg]"], color=COLORS["estimated"], lw=1, label="estimated (WCME)"
        )
        decorate(ax, ylabel=f"rot {name} [deg]", legend=axis == 0)
    ax = axes[3]
    for axis, colour in zip(range(3), ("tab:blue", "tab:orange", "tab:purple")):
        ax.plot(frame, errors.iloc[:, axis], color=colour, lw=0.8, label=f"|error| rot {'xyz'[axis]}")
    deformation_axis(ax, frame, sequence.amplitude * 1e3, ylabel="deformation [mm]")
    decorate(ax, xlabel="frame", ylabel="|error| [deg]")
    ax.legend(fontsize=8, ncol=3, loc="upper left")
    fig.suptitle("Fig. 3b: applied (blue) and WCME-estimated (red) rotation, axes phase-shifted")
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# Vertices WCME uses (Fig. 4)


def vertex_counts_figure(sequence, used, counts_by_amplitude: dict) -> Figure:
    """Fig. 4: vertices WCME uses per frame, against the amplitude, and for other peak amplitudes.

    Parameters
    ----------
    sequence : wcme.synthetic.SyntheticSequence
    used : (F,) int array
        WCME's count per frame of ``sequence``.
    counts_by_amplitude : dict
        :func:`wcme.table1.counts_by_amplitude`, three peaks (drawn olive, blue, purple).
    """
    rigid_count = int(sequence.rigid_mask.sum())
    fig, (by_frame, by_amplitude, by_peak) = plt.subplots(
        1, 3, figsize=(15, 4.5), gridspec_kw=dict(width_ratios=[2.2, 1, 1.2])
    )
    frame = np.arange(sequence.n_frames)
    by_frame.plot(frame, used, color=COLORS["applied"], lw=1.2, label="vertices used by WCME")
    by_frame.axhline(rigid_count, color="k", ls="--", lw=1, label=f"truly rigid vertices ({rigid_count})")
    by_frame.axhline(
        len(sequence.flexible), color="0.5", ls=":", lw=1, label=f"all vertices ({len(sequence.flexible)})"
    )
    deformation_axis(by_frame, frame, sequence.amplitude * 1e3, fill=False)
    decorate(
        by_frame,
        title="(a) vertices used per frame (blue), deformation (green)",
        xlabel="frame",
        ylabel="vertices used",
        ylim=(0, 680),
        legend=False,
    )
    by_frame.legend(loc="lower left", fontsize=8)
    by_amplitude.scatter(sequence.amplitude * 1e3, used, s=8, color=COLORS["applied"])
    by_amplitude.axhline(rigid_count, color="k", ls="--", lw=1)
    decorate(
        by_amplitude,
        title="(b) against the amplitude",
        xlabel="deformation amplitude [mm]",
        ylabel="vertices used",
        ylim=(0, 680),
    )
    peak_colours = ("tab:olive", "tab:blue", "tab:purple")
    for (amplitude, (wave, counts)), colour in zip(counts_by_amplitude.items(), peak_colours):
        by_peak.plot(
            wave * 1e3 / (amplitude * 1e3),
            counts,
            ".",
            ms=4,
            color=colour,
            label=f"peak {amplitude * 1e3:g} mm (fewest {counts.min()})",
        )
    by_peak.axhline(rigid_count, color="k", ls="--", lw=1)
    decorate(
        by_peak,
        title="(c) other peak amplitudes",
        xlabel="amplitude / peak amplitude",
        ylabel="vertices used",
        ylim=(0, 680),
    )
    by_peak.legend(fontsize=8, loc="lower left")
    fig.suptitle("Fig. 4: vertices WCME uses, against the applied deformation")
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# Line fitting with WCME's weights (Fig. 2)


def _line_fit_trial(ax: Axes, samples, histories: dict, trial: int, power_colors: dict) -> None:
    """Panel (a) of :func:`line_fitting_figure`: one trial's points and the lines fitted to them."""
    x, y, outlier = samples.x, samples.y[trial], samples.outlier[trial]
    ax.plot(x[~outlier], y[~outlier], "o", color="0.3", ms=4, label="inliers")
    ax.plot(x[outlier], y[outlier], "x", color="tab:red", ms=6, label="outliers")
    reference_slope, reference_intercept = samples.inlier_fit()
    cos2 = histories[2]
    lines = {
        "fit on inliers only (reference)": (reference_slope[trial], reference_intercept[trial], "k", "-"),
        "all points (iteration 0)": (cos2.slope[0, trial], cos2.intercept[0, trial], "0.6", "--"),
        "cos², after 1 re-weighting": (cos2.slope[1, trial], cos2.intercept[1, trial], power_colors[2], "-"),
        "cos², end of the loop": (cos2.slope[-1, trial], cos2.intercept[-1, trial], power_colors[2], ":"),
    }
    for label, (a, b, color, style) in lines.items():
        ax.plot(x, a * x + b, color=color, ls=style, lw=1.5, label=label)
    last_rigid = cos2.rigid[trial]
    ax.plot(
        x[last_rigid],
        y[last_rigid],
        "s",
        mfc="none",
        mec=power_colors[2],
        ms=9,
        label="points left rigid at the end",
    )
    decorate(ax, title="(a) one trial", xlabel="x (arbitrary units)", ylabel="y (arbitrary units)")
    ax.legend(fontsize=8)


def line_fitting_figure(
    samples,
    histories: dict,
    curves,
    *,
    no_outliers,
    share_3d,
    cuts,
    power_colors: dict,
    trial: int = 0,
    n_iterations: int,
    n_outliers: int,
) -> Figure:
    """Fig. 2: (a) one trial, (b) the error over the weight loop, (c) the share of points kept
    rigid, (d) the cut of the scale rule on pure noise.

    Parameters
    ----------
    samples : wcme.linefit.LineSamples
    histories : dict of {power: weight-loop history}
        :func:`wcme.linefit.run_powers` on ``samples``.
    curves : pandas.DataFrame
        :func:`wcme.linefit.compare_powers` of ``histories``.
    no_outliers : weight-loop history
        cos² on samples without outliers (drawn in c).
    share_3d : pandas.DataFrame
        :func:`wcme.linefit.rigid_share_3d` (drawn in c).
    cuts : pandas.DataFrame
        :func:`wcme.linefit.scale_rule_cutoffs` (drawn in d).
    power_colors : dict of {power: colour}
    trial : int
        The trial of panel (a).
    n_iterations, n_outliers : int
        The loop's cap (x range) and the outliers per trial (the inlier share in c).
    """
    n_points = samples.x.shape[0]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    _line_fit_trial(axes[0, 0], samples, histories, trial, power_colors)
    ax = axes[0, 1]
    for power in histories:
        curve = curves[curves.power == power]
        ax.plot(curve.iteration, curve["median"], color=power_colors[power], label=f"cos$^{power}$")
        ax.fill_between(curve.iteration, curve.q25, curve.q75, color=power_colors[power], alpha=0.15)
    decorate(
        ax,
        title="(b) error against the inlier fit (median, IQR)",
        xlabel="iteration of the weight loop",
        ylabel="Σ distance between the lines (arbitrary units)",
        yscale="log",
        xscale="symlog",
        xlim=(0, n_iterations),
    )
    ax = axes[1, 0]
    for power in histories:
        curve = curves[curves.power == power]
        ax.plot(
            curve.iteration,
            curve.n_rigid / n_points,
            color=power_colors[power],
            label=f"line, {n_outliers} outliers, cos$^{power}$",
        )
    ax.plot(
        np.arange(no_outliers.n_rigid.shape[0]),
        np.median(no_outliers.n_rigid, axis=1) / n_points,
        color="k",
        ls="--",
        label="line, no outliers, cos²",
    )
    ax.plot(
        share_3d.iteration, share_3d.kept, color="tab:red", lw=2, label="3-D WCME, rigid model (651 vertices)"
    )
    ax.axhline(1 - n_outliers / n_points, color="0.5", lw=0.8, ls=":")
    decorate(
        ax,
        title="(c) share of points classed rigid (median)",
        xlabel="iteration of the weight loop",
        ylabel="share rigid (fraction of the points)",
        xscale="symlog",
        xlim=(0, n_iterations),
        ylim=(0, 1.05),
    )
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    for k, style in zip((1, 2, 3), ("-", "--", "-.")):
        part = cuts[cuts.dimensions == k]
        ax.plot(part.iteration, part.cut, color="k", ls=style, label=f"{k}-D residuals")
    decorate(
        ax,
        title="(d) the cut 2·mean on pure noise, no refitting",
        xlabel="iteration",
        ylabel="cut e = 2ē [noise σ]",
        ylim=(0, 3.5),
    )
    fig.suptitle(f"Fig. 2: WCME weights on a line fit, {samples.y.shape[0]} trials", y=1.0)
    fig.tight_layout()
    return fig


def line_fitting_setups_figure(
    setup_curves, *, power_colors: dict, n_points: int, n_iterations: int
) -> Figure:
    """Fig. 2 under other setups: one panel per outlier count, vertical (solid) and perpendicular
    (dashed) residuals, the median error over the weight loop per power."""
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=True)
    for ax, (n_outliers, group) in zip(axes, setup_curves.groupby("n_outliers")):
        for (residual, power), curve in group.groupby(["residual", "power"]):
            ax.plot(
                curve.iteration,
                curve["median"],
                color=power_colors[power],
                ls="-" if residual == "vertical" else "--",
                label=f"cos$^{power}$, {residual}" if ax is axes[0] else None,
            )
        decorate(
            ax,
            title=f"{n_outliers} outliers of {n_points}",
            xlabel="iteration of the weight loop",
            yscale="log",
            xscale="symlog",
            xlim=(0, n_iterations),
        )
    axes[0].set_ylabel("median Σ distance between the lines (arbitrary units)")
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle("Fig. 2 under other setups (solid: vertical residuals, dashed: perpendicular)")
    fig.tight_layout()
    return fig


def line_fitting_readings_figure(
    offset_summary, *, end_share: float, offset_shares: dict, power_colors: dict
) -> Figure:
    """Fig. 2's second reading: (a) median error by the outliers' offset per power, (b) cos²'s
    lowest win share at the loop's end and at each offset."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    ax = axes[0]
    for power in offset_summary.columns:
        ax.plot(
            offset_summary.index,
            offset_summary[power],
            "o-",
            color=power_colors[power],
            label=f"cos$^{power}$",
        )
    decorate(
        ax,
        title="(a) second reading: one re-weighting, fixed offsets",
        xlabel="outliers' offset [noise σ]",
        ylabel="median Σ distance between the lines (arbitrary units)",
        yscale="log",
    )
    ax = axes[1]
    ax.bar(
        ["loop end\n(iteration axis)", *[f"{k:g} σ" for k in offset_shares]],
        [end_share, *offset_shares.values()],
        color="tab:green",
    )
    ax.axhline(0.5, color="k", ls="--", lw=1)
    decorate(
        ax,
        title="(b) cos²'s lowest win share against any power (untied trials)",
        ylabel="win share (fraction of the trials)",
        ylim=(0, 1),
        legend=False,
    )
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# Figures of the whole-sequence study (:mod:`wcme.studies.sequence_study`)


def sequence_statistic_figure(sequence, test) -> Figure:
    """Histogram of the energy test's per-point statistic, rigid and flexible points apart, with the cut.

    Parameters
    ----------
    sequence : wcme.synthetic.SyntheticSequence
    test : the ``"test"`` entry of an ``estimate_sequence`` result's options
        (``statistic`` and ``cut`` per point, ``components``).
    """
    fig, ax = plt.subplots(figsize=(8, 3.6))
    bins = np.logspace(np.log10(np.nanmin(test.statistic)), np.log10(np.nanmax(test.statistic)), 60)
    for mask, label, color in (
        (sequence.rigid_mask, "truly rigid points", COLORS["rigid"]),
        (~sequence.rigid_mask, "flexible points", COLORS["flexible"]),
    ):
        ax.hist(test.statistic[mask], bins=bins, alpha=0.6, label=label, color=color)
    ax.axvline(np.nanmedian(test.cut), color="black", ls="--", lw=1, label="cut (end of the noise-only F)")
    decorate(
        ax,
        title=f"Per-point statistic, {test.components} temporal components",
        xlabel="energy in the leading components / noise level (F ratio)",
        ylabel="points",
        xscale="log",
    )
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# Figures of Table 1's study (:mod:`wcme.table1`)

#: Names of the three estimators of the frame-by-frame figures of Table 1's study.
TABLE1_NAMES = {"wcme": "WCME", "oracle": "truly rigid vertices (oracle)", "all_points": "all points"}


def table1_why_figure(
    sequence, per_frame, composition, kept, by_amplitude, offset_fits: dict, bump_sequence, bump_errors
) -> Figure:
    """Why WCME trails the oracle on one sequence: (a) rotation error per frame, (b) against the
    amplitude, (c) the vertices WCME uses by offset, (d) the flexible ones it keeps, (e) least
    squares on rigid + small-offset vertices, (f) mean error by band of amplitude.

    Parameters
    ----------
    sequence : wcme.synthetic.SyntheticSequence
    per_frame : pandas.DataFrame
        :func:`wcme.table1.frame_errors` of WCME, the oracle and all points.
    composition : pandas.DataFrame
        :func:`wcme.table1.rigid_set_composition` of WCME's estimate.
    kept : pandas.DataFrame
        :func:`wcme.table1.kept_share_by_offset`.
    by_amplitude : pandas.DataFrame
        :func:`wcme.table1.mean_by_amplitude` of ``per_frame``.
    offset_fits : dict of {label: DataFrame}
        :func:`wcme.table1.small_offset_fits` for the default and the bump deformation.
    bump_sequence, bump_errors
        The Gaussian-bump sequence and its :func:`wcme.table1.frame_errors`.
    """
    names = TABLE1_NAMES
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    ax = axes[0, 0]
    for name in ("all_points", "oracle", "wcme"):
        ax.plot(
            per_frame.index,
            per_frame[name],
            color=COLORS[name],
            lw=0.8 if name != "wcme" else 1.2,
            label=names[name],
            zorder=3 if name == "wcme" else 2,
        )
    deformation_axis(ax, per_frame.index, per_frame.amplitude_mm)
    decorate(
        ax, title="(a) rotation error per frame", xlabel="frame", ylabel="rotation error [deg]", yscale="log"
    )
    ax.legend(fontsize=8, loc="upper left")

    ax = axes[0, 1]
    deformed = per_frame.amplitude_mm > 0
    for name, label in names.items():
        ax.scatter(
            per_frame.amplitude_mm[deformed],
            per_frame[name][deformed],
            s=8,
            color=COLORS[name],
            label=label,
        )
    decorate(
        ax,
        title="(b) error against amplitude (deformed frames)",
        xlabel="deformation amplitude [mm]",
        ylabel="rotation error [deg]",
        yscale="log",
        legend=False,
    )
    ax.legend(fontsize=8, loc="upper right")

    ax = axes[0, 2]
    columns = [c for c in composition.columns if c.endswith("used") and c != "used"]
    colours = [COLORS["rigid"], "#fdd0a2", "#fdae6b", "#f16913", "#d94801", "#7f2704"]
    ax.stackplot(composition.index, *[composition[c] for c in columns], labels=columns, colors=colours)
    ax.axhline(sequence.rigid_mask.sum(), color="k", ls="--", lw=1, label="truly rigid vertices")
    deformation_axis(ax, composition.index, composition.amplitude_mm, fill=False, lw=1)
    decorate(
        ax,
        title="(c) vertices WCME uses, by offset (σ = 1 mm)",
        xlabel="frame",
        ylabel="vertices used",
        legend=False,
    )
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.12))

    ax = axes[1, 0]
    centres = (kept.low_mm + kept.high_mm) / 2
    ax.step(kept.high_mm, kept.kept_share, where="pre", color=COLORS["wcme"])
    ax.scatter(centres, kept.kept_share, s=10, color=COLORS["wcme"])
    decorate(
        ax,
        title="(d) flexible vertices WCME keeps, by their offset",
        xlabel="offset of the vertex [mm]",
        ylabel="share kept (deformed frames)",
        xscale="log",
        xlim=(0.4, 70),
    )

    ax = axes[1, 1]
    for (label, table), colour in zip(offset_fits.items(), ("tab:red", "tab:purple")):
        ax.plot(table.threshold_sigma, table.deformed_error_deg, "o-", color=colour, label=label)
    ax.axhline(
        per_frame.loc[deformed, "wcme"].mean(), color="tab:red", ls="--", label="WCME, thin-plate spline"
    )
    ax.axhline(
        bump_errors.loc[bump_sequence.deformed, "wcme"].mean(),
        color="tab:purple",
        ls="--",
        label="WCME, Gaussian bump",
    )
    ax.axhline(
        per_frame.loc[deformed, "oracle"].mean(),
        color=COLORS["oracle"],
        ls=":",
        label="oracle, thin-plate spline",
    )
    decorate(
        ax,
        title="(e) least squares on rigid + flexible offset < k σ",
        xlabel="k [noise σ]",
        ylabel="mean rotation error, deformed [deg]",
    )
    ax.legend(fontsize=8)

    ax = axes[1, 2]
    x = np.arange(len(by_amplitude))
    for i, (name, label) in enumerate(names.items()):
        ax.bar(x + (i - 1) * 0.27, by_amplitude[name], width=0.27, color=COLORS[name], label=label)
    ax.set_xticks(x, by_amplitude.index, rotation=45, ha="right")
    decorate(
        ax,
        title="(f) mean error by amplitude band",
        xlabel="deformation amplitude",
        ylabel="mean rotation error [deg]",
        yscale="log",
    )
    fig.suptitle("Why WCME is not within 1.3× of the truly-rigid fit on the default synthetic sequence")
    fig.tight_layout()
    return fig


def table1_sensitivity_figure(sensitivity_table, groups: dict, *, n_frames: int) -> Figure:
    """Mean rotation error of WCME, the oracle and all points for each variant, one panel per group
    (bars: deformed frames; diamonds: at rest).

    Parameters
    ----------
    sensitivity_table : pandas.DataFrame
        :func:`wcme.table1.sensitivity`.
    groups : dict of {group: {variant label: options}}
    n_frames : int
        Frames per variant (for the title).
    """
    names = TABLE1_NAMES
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.2))
    for ax, (group, members) in zip(axes, groups.items()):
        labels = list(members)
        x = np.arange(len(labels))
        for i, name in enumerate(("wcme", "oracle", "all_points")):
            part = sensitivity_table.xs(name, level="method").reindex(labels)
            ax.bar(
                x + (i - 1) * 0.27,
                part["deformed"],
                width=0.27,
                color=COLORS[name],
                label=f"{names[name]}, deformed frames" if ax is axes[0] else None,
            )
            ax.scatter(
                x + (i - 1) * 0.27,
                part["at rest"],
                marker="D",
                s=25,
                facecolor="white",
                edgecolor="k",
                zorder=3,
                label="at rest (on each method's bar)" if ax is axes[0] and i == 0 else None,
            )
        ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
        decorate(ax, title=group, ylabel="mean rotation error [deg]", yscale="log", legend=False)
    fig.legend(loc="lower center", ncol=4, fontsize=8, bbox_to_anchor=(0.5, -0.02))
    fig.suptitle(f"Sensitivity of WCME and the truly-rigid fit ({n_frames} frames per variant, same noise)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


#: Colour codes of the ledger's verdicts in :func:`table1_verdict_figure` (-1: another verdict).
VERDICT_CODES = {"differs": 0, "partly": 1, "holds": 2}


def table1_verdict_figure(verdicts, entries) -> Figure:
    """The ledger's verdict on each of the paper's Table 1 entries (columns) under each reading (rows)."""
    shown = list(verdicts.index)
    code = verdicts.apply(lambda column: column.map(VERDICT_CODES)).fillna(-1).astype(int).to_numpy()
    fig, ax = plt.subplots(figsize=(9, 0.26 * len(shown) + 2.2))
    colours = mcolors.ListedColormap(["#bdbdbd", "#d73027", "#fee08b", "#1a9850"])
    ax.imshow(code, aspect="auto", cmap=colours, vmin=-1, vmax=2, interpolation="nearest")
    ax.set_xticks(range(len(entries)), [e.replace("_", " ") for e in entries], rotation=90)
    ax.set_yticks(range(len(shown)), shown)
    ax.tick_params(labelsize=9, top=True, labeltop=True, bottom=True, labelbottom=True)
    ax.grid(False)
    decorate(
        ax,
        title=(
            "The paper's Table 1 entries under each reading\n"
            "(green holds, yellow partly, red differs, grey another verdict)"
        ),
        legend=False,
    )
    fig.tight_layout()
    return fig


def table1_readings_figure(
    by_reading,
    distance,
    *,
    shown,
    widths,
    peaks_mm,
    default_peak_mm: float,
    ratio_limit: float,
    paper_consistent: str,
) -> Figure:
    """(a) WCME / oracle on mean rot x against the offset direction per model width; (b) the distance
    to the paper's mean rotation errors per width and peak.

    Parameters
    ----------
    by_reading : pandas.DataFrame
        :func:`wcme.table1.readings_table`, indexed by reading.
    distance : pandas.Series
        :func:`wcme.table1.paper_distance` by reading.
    shown : list of str
        The readings drawn in (a).
    widths, peaks_mm : sequences of float
        The readings' model widths (metres) and peaks (mm).
    default_peak_mm, ratio_limit : float
        The peak of panel (a) and the criterion drawn there.
    paper_consistent : str
        The paper-consistent reading (for the title).
    """
    width_colours = dict(zip(widths, ("tab:red", "tab:orange", "tab:green", "tab:blue")))
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    ax = axes[0]
    for width, colour in width_colours.items():
        part = by_reading.loc[shown].query("width_m == @width and peak_mm == @default_peak_mm")
        ax.plot(part.offset_direction_deg, part.rot_x_mean_ratio, "o-", color=colour, label=f"{width:g} m")
    ax.axhline(ratio_limit, color="k", ls="--", lw=1, label=f"{ratio_limit}× (criterion)")
    decorate(
        ax,
        title="(a) WCME / oracle, mean rot x (20 mm peak)",
        xlabel="offset direction φ [deg from +z]",
        ylabel="WCME / oracle",
        yscale="log",
    )
    ax = axes[1]
    for peak, style in zip(peaks_mm, (":", "-", "--")):
        for width, colour in width_colours.items():
            part = by_reading.loc[distance.index].query("width_m == @width and peak_mm == @peak")
            ax.plot(
                part.offset_direction_deg,
                distance[part.index],
                ls=style,
                marker="o",
                ms=4,
                color=colour,
                label=f"{width:g} m, {peak:g} mm",
            )
    decorate(
        ax,
        title="(b) distance to the paper's mean rotation errors",
        xlabel="offset direction φ [deg from +z]",
        ylabel="RMS of log10(ours / paper)",
    )
    ax.legend(fontsize=9, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="width, peak")
    fig.suptitle(f"Table 1 under the readings of section 2.2; paper-consistent: {paper_consistent}")
    fig.tight_layout()
    return fig
