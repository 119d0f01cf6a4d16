"""Maya ASCII scenes (``.ma``): marker tracks from ``animCurveTL`` nodes, with the scene's units."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ._types import (
    Capture,
    CaptureError,
    _check_file,
    _fail,
    _scale_or_fail,
    length_unit_scale,
)

#: Maya's named time units, in units per second (``currentUnit -t``); ``<N>fps`` is read too.
MAYA_TIME_UNITS = {
    "game": 15.0,
    "film": 24.0,
    "pal": 25.0,
    "ntsc": 30.0,
    "show": 48.0,
    "palf": 50.0,
    "ntscf": 60.0,
    "hour": 1 / 3600,
    "min": 1 / 60,
    "sec": 1.0,
    "millisec": 1000.0,
    "2fps": 2.0,
    "3fps": 3.0,
    "4fps": 4.0,
    "5fps": 5.0,
    "6fps": 6.0,
    "8fps": 8.0,
    "10fps": 10.0,
    "12fps": 12.0,
    "16fps": 16.0,
    "20fps": 20.0,
    "40fps": 40.0,
    "75fps": 75.0,
    "80fps": 80.0,
    "100fps": 100.0,
    "120fps": 120.0,
    "125fps": 125.0,
    "150fps": 150.0,
    "200fps": 200.0,
    "240fps": 240.0,
    "250fps": 250.0,
    "300fps": 300.0,
    "375fps": 375.0,
    "400fps": 400.0,
    "500fps": 500.0,
    "600fps": 600.0,
    "750fps": 750.0,
    "1200fps": 1200.0,
    "1500fps": 1500.0,
    "2000fps": 2000.0,
    "3000fps": 3000.0,
    "6000fps": 6000.0,
    "23.976fps": 24000 / 1001,
    "29.97fps": 30000 / 1001,
    "29.97df": 30000 / 1001,
    "47.952fps": 48000 / 1001,
    "59.94fps": 60000 / 1001,
    "44100fps": 44100.0,
    "48000fps": 48000.0,
}

#: Maya's defaults when a scene declares no ``currentUnit``.
MAYA_DEFAULT_LINEAR_UNIT = "centimeter"
MAYA_DEFAULT_TIME_UNIT = "film"

#: How far a key time may sit off the frame grid, as a fraction of the frame interval.
GRID_TOLERANCE = 1e-3

#: A Maya scene whose key times span more than this many times as many frames as have
#: a key is refused before its frames are allocated (a key far from the others, such as
#: one at t = 1e12, would otherwise ask for terabytes of empty frames).
MAYA_MAX_SPAN_RATIO = 10


def maya_time_unit_rate(unit: str, where: str = "") -> float:
    """Units per second of a Maya time unit (``"film"`` = 24, ``"ntscf"`` = 60, ``"90fps"`` = 90)."""
    key = str(unit).strip().strip('"').lower()
    if key in MAYA_TIME_UNITS:
        return MAYA_TIME_UNITS[key]
    match = re.fullmatch(r"(\d+(?:\.\d+)?)fps", key)
    if match and float(match.group(1)) > 0:
        return float(match.group(1))
    raise CaptureError(
        f"{where + ': ' if where else ''}Maya time unit {unit!r} is not known; "
        "expected game, film, pal, ntsc, show, palf, ntscf, sec, millisec or <N>fps"
    )


_MAYA_AXES = {"tx": 0, "ty": 1, "tz": 2, "translatex": 0, "translatey": 1, "translatez": 2}
_CURVE_NAME = re.compile(r"^(?P<marker>.+?)_(?:translate|t)(?P<axis>[XYZxyz])$")
_KTV = re.compile(
    r"^setAttr\s+(?:-(?:s|size)\s+(?P<size>\d+)\s+)?(?:-\w+\s+(?:on|off|yes|no|true|false)\s+)*"
    r'"\.(?:ktv|keyTimeValue)(?:\[(?P<start>\d+)(?::(?P<stop>\d+))?\])?"\s*(?P<values>.*)$',
    re.S,
)
_NODE_NAME = re.compile(r'-n(?:ame)?\s+"([^"]+)"')
_MAYA_END = re.compile(r"(?m)^//\s*End of\b[^\n]*\s*\Z")
_CONNECT = re.compile(r'^connectAttr\s+(?:-\w+\s+)*"([^"]+)"\s+"([^"]+)"')


def _maya_statements(text: str):
    """Split Maya ASCII text into statements (``;``-terminated, quote-aware), comments dropped.

    Returns the statements and whatever text trails the last ``;``.
    """
    text = re.sub(r"(?m)^[ \t]*//[^\n]*", "", text)
    pieces = text.split(";")
    statements, pending, inside_string = [], [], False
    for piece in pieces[:-1]:
        pending.append(piece)
        quotes = piece.count('"') - piece.count('\\"')
        if quotes % 2:
            inside_string = not inside_string
        if not inside_string:
            statements.append(";".join(pending).strip())
            pending = []
    trailing = ";".join(pending + [pieces[-1]]).strip()
    return statements, trailing


def _maya_current_unit(statement: str, path):
    """Linear and time unit of a ``currentUnit`` statement (None for those not given)."""
    tokens = statement.split()
    linear = time = None
    for flag, value in zip(tokens[1:], tokens[2:]):
        if flag in ("-l", "-linear"):
            linear = value.strip('"')
        elif flag in ("-t", "-time"):
            time = value.strip('"')
    return linear, time


def _parse_key_values(match, node, path):
    """(indices, times, values) of one ``.ktv`` statement of node ``node``."""
    numbers = match.group("values").split()
    try:
        values = np.array(numbers, dtype=float)
    except ValueError:
        raise _fail(path, f"curve {node!r} has a key list that is not numbers") from None
    if values.size % 2:
        raise _fail(
            path,
            f"curve {node!r} has an odd number of values in a key list "
            "(time-value pairs expected; truncated file?)",
        )
    start = int(match.group("start") or 0)
    stop = int(match.group("stop") or (start + values.size // 2 - 1))
    if stop - start + 1 != values.size // 2:
        raise _fail(
            path,
            f"curve {node!r} declares keys [{start}:{stop}] but lists {values.size // 2} (truncated file?)",
        )
    return np.arange(start, stop + 1), values[0::2], values[1::2]


def read_maya_ascii(path: str | Path, *, units: str | None = None) -> Capture:
    """Read marker curves from a Maya ASCII scene.

    Every ``animCurveTL`` node that drives a ``translateX|Y|Z`` attribute
    (found from its ``connectAttr``, or else from a node name
    ``<Marker>_translateX|Y|Z``) is one coordinate of the marker it drives.
    Key times are converted with the scene's ``currentUnit -t`` (Maya's
    default, film = 24 per second, when absent) and must lie on one grid of
    evenly spaced frames; the frame rate is the inverse of that spacing.
    Values are converted with ``currentUnit -l`` (default centimetres). The
    values are the curves' own (local translation); parent transforms are
    not applied.

    Frames a marker has no key for are NaN. The three curves of one marker
    must have the same key times.

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Overrides the scene's linear unit.

    Returns
    -------
    Capture, markers in the order their first curve appears in the scene.

    Raises
    ------
    CaptureError
        No marker curves; a marker without all three curves; curves of one
        marker of unequal length (or with different key times); key times off
        an even grid; key times spanning more than :data:`MAYA_MAX_SPAN_RATIO`
        times as many frames as hold keys (a stray key, refused before the
        frames are allocated); a key list that does not match its declared
        size or range, or a statement cut off at the end (truncated file).
    """
    path = _check_file(path)
    text = path.read_text(encoding="utf-8", errors="replace")
    if text.startswith("//Maya ASCII") and _MAYA_END.search(text) is None:
        raise _fail(
            path,
            "has no closing '// End of <name>.ma' line, which Maya writes last; "
            "the file looks truncated (copy it again)",
        )
    statements, trailing = _maya_statements(text)
    if trailing:
        raise _fail(path, f"ends inside a statement ({trailing[:40]!r}...); the file looks truncated")
    linear_unit, time_unit = MAYA_DEFAULT_LINEAR_UNIT, MAYA_DEFAULT_TIME_UNIT
    curves: dict[str, dict] = {}
    connections: dict[str, str] = {}
    current = None  # the animCurveTL node that relative setAttr statements apply to
    for statement in statements:
        head = statement[:16]
        if head.startswith("currentUnit"):
            linear, time = _maya_current_unit(statement, path)
            linear_unit = linear or linear_unit
            time_unit = time or time_unit
        elif head.startswith("createNode") or head.startswith("select"):
            current = None
            if statement.split(None, 2)[1:2] == ["animCurveTL"]:
                name = _NODE_NAME.search(statement)
                if name is None:
                    raise _fail(path, f"an animCurveTL node has no name ({statement[:60]!r})")
                current = curves.setdefault(name.group(1), {"size": None, "keys": []})
        elif current is not None and head.startswith("setAttr"):
            match = _KTV.match(statement)
            if match is None:
                continue
            if match.group("start") is None and not match.group("values").strip():
                current["size"] = int(match.group("size")) if match.group("size") else None
            else:
                current["keys"].append(match)
        elif head.startswith("connectAttr"):
            match = _CONNECT.match(statement)
            if match:
                source, target = match.groups()
                node, _, attribute = source.rpartition(".")
                if attribute in ("o", "output"):
                    connections[node.split("|")[-1]] = target

    # Which marker coordinate does each curve drive?
    coordinates: dict[str, dict[int, str]] = {}
    for node in curves:
        marker = axis = None
        target = connections.get(node)
        if target is not None:
            target_node, _, attribute = target.rpartition(".")
            if attribute.lower() in _MAYA_AXES:
                marker, axis = target_node.split("|")[-1], _MAYA_AXES[attribute.lower()]
        if marker is None:
            match = _CURVE_NAME.match(node)
            if match:
                marker, axis = match.group("marker"), "xyz".index(match.group("axis").lower())
        if marker is None:
            continue  # an animCurveTL that drives something other than a translation
        axes = coordinates.setdefault(marker, {})
        if axis in axes:
            raise _fail(
                path, f"marker {marker!r} has two curves for axis {'xyz'[axis]} ({axes[axis]!r} and {node!r})"
            )
        axes[axis] = node
    if not coordinates:
        raise _fail(
            path,
            "holds no marker curves (animCurveTL nodes driving translateX|Y|Z); "
            "is it a motion-capture scene?",
        )

    time_rate = maya_time_unit_rate(time_unit, str(path))
    scale = length_unit_scale(units, str(path)) if units else _scale_or_fail(linear_unit, path)

    # Keys of every curve: check against its declared size and index range.
    samples: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for marker, axes in coordinates.items():
        missing_axes = [("X", "Y", "Z")[a] for a in range(3) if a not in axes]
        if missing_axes:
            raise _fail(
                path, f"marker {marker!r} has no translate{'/'.join(missing_axes)} curve (truncated file?)"
            )
        for axis in range(3):
            node = axes[axis]
            parsed = [_parse_key_values(match, node, path) for match in curves[node]["keys"]]
            if not parsed:
                raise _fail(path, f"curve {node!r} has no keys")
            indices = np.concatenate([p[0] for p in parsed])
            times = np.concatenate([p[1] for p in parsed])
            values = np.concatenate([p[2] for p in parsed])
            size = curves[node]["size"]
            if size is not None and (
                indices.size != size or not np.array_equal(np.sort(indices), np.arange(size))
            ):
                raise _fail(
                    path, f"curve {node!r} declares {size} keys but holds {indices.size} (truncated file?)"
                )
            order = np.argsort(times, kind="stable")
            samples[node] = times[order], values[order]
        lengths = [samples[axes[a]][0].size for a in range(3)]
        if len(set(lengths)) > 1:
            raise _fail(
                path,
                f"curves of unequal length for marker {marker!r}: "
                + ", ".join(f"{axes[a]} has {n} keys" for a, n in enumerate(lengths)),
            )
        if not (
            np.array_equal(samples[axes[0]][0], samples[axes[1]][0])
            and np.array_equal(samples[axes[0]][0], samples[axes[2]][0])
        ):
            raise _fail(path, f"the X, Y and Z curves of marker {marker!r} have different key times")

    # One frame grid for all curves.
    all_times = [samples[axes[0]][0] for axes in coordinates.values()]
    spacings = np.concatenate([np.diff(times) for times in all_times])
    if np.any(spacings <= 0):
        raise _fail(path, "a curve has two keys at the same time")
    if spacings.size == 0:
        raise _fail(path, "every curve has a single key, so no frame rate can be found")
    step = float(np.median(spacings))
    start = min(float(times[0]) for times in all_times)
    positions = [(times - start) / step for times in all_times]
    off_grid = [np.abs(p - np.round(p)).max() for p in positions]
    if max(off_grid) > GRID_TOLERANCE:
        marker = list(coordinates)[int(np.argmax(off_grid))]
        raise _fail(
            path,
            f"key times of marker {marker!r} are not on an even grid of frames {step:g} {time_unit} apart",
        )
    frame_indices = [np.round(p).astype(np.int64) for p in positions]
    n_frames = max(int(index[-1]) for index in frame_indices) + 1
    keyed = int(np.unique(np.concatenate(frame_indices)).size)
    if n_frames > MAYA_MAX_SPAN_RATIO * keyed:
        last = max(float(times[-1]) for times in all_times)
        raise _fail(
            path,
            f"its key times span {n_frames:,} frames of {step:g} {time_unit} but only {keyed:,} "
            f"of them have keys (a key far from the others, at {last:g} {time_unit}?); "
            "remove the stray key",
        )
    points = np.full((n_frames, len(coordinates), 3), np.nan)
    for m, (axes, index) in enumerate(zip(coordinates.values(), frame_indices)):
        for axis in range(3):
            points[index, m, axis] = samples[axes[axis]][1] * scale
    frame_rate = float(np.round(time_rate / step, 6))
    return Capture(
        points=points,
        marker_names=list(coordinates),
        frame_rate=frame_rate,
        source=path.name,
        start_time=start / time_rate,
    )
