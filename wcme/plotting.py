"""Plot chrome and figure output shared by every notebook.

Nothing here changes matplotlib's state on import: call :func:`use_style` once
at the top of a notebook.
"""

from __future__ import annotations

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
    import itertools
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
