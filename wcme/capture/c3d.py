"""C3D marker files (``.c3d``): the bulk reader, the frame-by-frame :class:`C3DStream` and the writers."""

from __future__ import annotations

import struct
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ._types import (
    Capture,
    CaptureError,
    _check_file,
    _fail,
    _scale_or_fail,
    length_unit_scale,
    unique_labels,
    zeros_as_missing,
)


def _ezc3d():
    try:
        import ezc3d
    except ImportError:  # pragma: no cover - ezc3d is pinned in environment.txt
        raise ImportError(
            "reading C3D files needs ezc3d: pip install ezc3d (or pip install wcme[capture])"
        ) from None
    return ezc3d


def _c3d_strings(reader, name: str) -> list[str]:
    """Entries of a C3D string parameter and its continuations (``LABELS``, ``LABELS2``, ...).

    The c3d package decodes each entry as UTF-8 (else Latin-1); a file with
    more than 255 entries continues the list in ``<NAME>2``, ``<NAME>3``...
    """
    entries: list[str] = []
    for k in range(1, 1000):
        param = reader.get(name if k == 1 else f"{name}{k}")
        if param is None:
            break
        if not param.dimensions or 0 in param.dimensions:
            continue
        entries.extend(str(entry).rstrip() for entry in np.ravel(param.string_array))
    return entries


_READER_CLASSES: dict = {}


def _c3d_reader_class(c3d):
    """``c3d.Reader`` with the first and last frame as Python integers.

    The package returns them as 16-bit integers, so ``last_frame + 1`` (its
    frame loop) and its ``frame_count`` wrap around to 0 at 65,535 frames.
    """
    if c3d not in _READER_CLASSES:

        class Reader(c3d.Reader):
            @property
            def first_frame(self):
                return int(super().first_frame)

            @property
            def last_frame(self):
                return int(super().last_frame)

        _READER_CLASSES[c3d] = Reader
    return _READER_CLASSES[c3d]


def _c3d_package():
    try:
        import c3d
    except ImportError:  # pragma: no cover - c3d is pinned in environment.txt
        raise ImportError("reading C3D files frame by frame needs the c3d package: pip install c3d") from None
    return c3d


#: Float32 layout of the frames of a floating-point C3D file, by its processor type (read in bulk
#: by :class:`C3DStream`; DEC files, whose floats are not IEEE, are read frame by frame).
_C3D_FLOAT_DTYPES = {"INTEL": "<f4", "MIPS": ">f4"}


class C3DStream:
    """A C3D file's 3-D points, read a chunk of frames at a time (the ``c3d`` package).

    Only the header and parameters are read on opening; :meth:`chunks` then
    reads the frames in order, so the memory needed is that of one chunk
    whatever the length of the capture. Floating-point Intel files (what
    most tools and :func:`write_c3d` write) are read a chunk per call; other
    encodings frame by frame through ``c3d.Reader.read_frames``.

    Attributes
    ----------
    marker_names : list of str
        ``POINT:LABELS`` (with ``LABELS2``...), blanks and repeats made
        distinct by :func:`unique_labels`.
    frame_rate : float, Hz
    n_frames, n_markers : int
    start_time : float, seconds
    scale : float, metres per file unit (``POINT:UNITS``, default mm); an ``(N, 1)``
        array when ``POINT:UNITS`` holds a different unit for some markers (one entry
        per marker, as Optotrak software writes it; entries all alike are one unit)
    source : str, the file name

    Samples flagged invalid (negative residual), not finite, or at exactly
    (0, 0, 0) are NaN.
    """

    def __init__(self, path, *, units: str | None = None):
        self.path = path = _check_file(path)
        c3d = _c3d_package()
        self._handle = path.open("rb")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._reader = reader = _c3d_reader_class(c3d)(self._handle)
            self.n_markers = int(reader.point_used)
            self.frame_rate = float(reader.point_rate)
            # Python integers: the package's frame_count wraps around in 16 bits at 65,535 frames
            first_frame, last_frame = int(reader.first_frame), int(reader.last_frame)
            labels = _c3d_strings(reader, "POINT:LABELS") if self.n_markers else []
            declared_units = _c3d_strings(reader, "POINT:UNITS")
        except CaptureError:
            self.close()
            raise
        except Exception as error:  # the c3d package raises many kinds on junk input
            self.close()
            raise _fail(path, f"is not a readable C3D file ({error})") from None
        if self.n_markers == 0:
            self.close()
            raise _fail(path, "holds no 3-D points")
        if last_frame < first_frame:
            self.close()
            raise _fail(
                path,
                f"declares first frame {first_frame} after last frame {last_frame} (header or "
                "POINT:FRAMES damaged); it cannot be read",
            )
        self.n_frames = last_frame - first_frame + 1
        if not (np.isfinite(self.frame_rate) and self.frame_rate > 0):
            self.close()
            raise _fail(
                path, f"declares a POINT:RATE of {self.frame_rate!r} Hz; pass a file with a positive rate"
            )
        self.marker_names = unique_labels(labels, self.n_markers)
        try:
            self.scale = self._point_scale(units, declared_units)
        except CaptureError:
            self.close()
            raise
        self.start_time = max(first_frame - 1, 0) / self.frame_rate
        self.source = path.name

    def _point_scale(self, units, declared):
        """Metres per file unit: one number, or ``(N, 1)`` when POINT:UNITS differs per marker."""
        if units:
            return _scale_or_fail(units, self.path)
        named = [unit.strip() for unit in declared if unit.strip()]
        if len(set(named)) <= 1:  # one unit, possibly repeated once per marker (Optotrak)
            return _scale_or_fail(named[0] if named else "mm", self.path)
        if len(declared) < self.n_markers:
            raise _fail(
                self.path,
                f"POINT:UNITS lists {len(declared)} different units ({', '.join(sorted(set(named)))}) "
                f"for {self.n_markers} markers; pass units= to say which one applies",
            )
        scales = [_scale_or_fail(unit.strip() or "mm", self.path) for unit in declared[: self.n_markers]]
        return np.array(scales)[:, None]

    def close(self) -> None:
        self._handle.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _float_layout(self):
        """(bytes per frame, float32 dtype) when the frames can be read in bulk, else None.

        IEEE floating-point files (Intel: little-endian, MIPS: big-endian) are read in bulk;
        integer and DEC files frame by frame (``c3d.Reader.proc_type`` is the processor's name).
        """
        reader = self._reader
        dtype = _C3D_FLOAT_DTYPES.get(str(reader.proc_type).upper())
        if reader.point_scale >= 0 or dtype is None:
            return None
        analog_words = int(reader.analog_used) * int(reader.analog_per_frame)
        return 4 * (4 * self.n_markers + analog_words), np.dtype(dtype)

    def chunks(self, chunk_frames: int = 10_000) -> Iterator[np.ndarray]:
        """Yield the frames in order as ``(k, N, 3)`` float arrays in metres, ``k <= chunk_frames``.

        Raises
        ------
        CaptureError
            When the file ends before the frame count its header declares.
        """
        reader, n_markers = self._reader, self.n_markers
        layout = self._float_layout()
        done = 0
        if layout is not None:
            frame_bytes, dtype = layout
            self._handle.seek((int(reader.header.data_block) - 1) * 512)
            while done < self.n_frames:
                k = min(chunk_frames, self.n_frames - done)
                raw = self._handle.read(k * frame_bytes)
                got = len(raw) // frame_bytes
                if got:
                    words = np.frombuffer(raw[: got * frame_bytes], dtype=dtype).reshape(got, -1)
                    block = words[:, : 4 * n_markers].reshape(got, n_markers, 4)
                    # invalid as c3d.Reader.read_frames has it: the fourth word, cast to a
                    # 32-bit integer, is negative (<= -1), or it is not finite
                    residual = block[..., 3]
                    yield self._points(block[..., :3], ~(np.isfinite(residual) & (residual > -1)))
                    done += got
                if got < k:
                    break
        else:
            buffer, invalid, count = [], [], 0
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for _, points, _ in reader.read_frames(copy=False):
                    buffer.append(np.array(points[:, :3], dtype=float))
                    invalid.append(points[:, 3] < 0)
                    count += 1
                    if len(buffer) == chunk_frames:
                        yield self._points(np.stack(buffer), np.stack(invalid))
                        done += len(buffer)
                        buffer, invalid = [], []
            if buffer:
                yield self._points(np.stack(buffer), np.stack(invalid))
                done += len(buffer)
        if done < self.n_frames:
            raise _fail(
                self.path, f"holds {done} frames but its header declares {self.n_frames} (truncated file?)"
            )

    def _points(self, xyz, invalid):
        points = np.asarray(xyz, dtype=float) * self.scale
        points[invalid] = np.nan
        points[~np.isfinite(points).all(axis=2)] = np.nan
        return zeros_as_missing(points)


def read_c3d(path: str | Path, *, units: str | None = None) -> Capture:
    """Read the 3-D points of a C3D file (with :class:`C3DStream`).

    The ``POINT:UNITS`` parameter gives the unit (C3D's usual ``mm`` when it
    is empty; one entry per marker, as Optotrak software writes it, is read
    too, and entries that differ scale each marker by its own),
    ``POINT:RATE`` the frame rate, the first frame number the start time,
    and ``POINT:LABELS`` (with ``LABELS2``... for long lists) the names; empty labels become
    ``point<i>`` and repeated ones get ``_2``, ``_3``... (:func:`unique_labels`).
    Samples that are not finite, have a negative residual (C3D's "invalid"
    flag) or sit at exactly (0, 0, 0) (many tools' way of writing an occluded
    marker) are NaN.

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Overrides ``POINT:UNITS``.

    Raises
    ------
    CaptureError
        When the file is not a readable C3D file, holds no points, declares
        its first frame after its last, or has fewer frames than its header
        declares (truncated file).
    """
    with C3DStream(path, units=units) as stream:
        chunks = list(stream.chunks(max(1, stream.n_frames)))
        points = np.concatenate(chunks) if chunks else np.zeros((0, stream.n_markers, 3))
        return Capture(
            points=points,
            marker_names=stream.marker_names,
            frame_rate=stream.frame_rate,
            source=stream.source,
            start_time=stream.start_time,
        )


#: Entries of one C3D string parameter (its dimensions are bytes); longer lists continue
#: in ``<NAME>2``, ``<NAME>3``... (as ``POINT:LABELS2`` in files of many markers).
C3D_ENTRIES_PER_PARAMETER = 255


def _add_c3d_strings(group, name: str, description: str, entries: list[str]) -> None:
    """Add a C3D string-array parameter, packed by bytes (UTF-8), continued past 255 entries."""
    encoded = [str(entry).encode("utf-8") for entry in entries]
    width = max([1] + [len(entry) for entry in encoded])
    if width > 255:
        long = next(entry for entry in entries if len(str(entry).encode("utf-8")) == width)
        raise ValueError(f"{name} entry {long[:40]!r}... is {width} bytes long; C3D holds at most 255")
    step = C3D_ENTRIES_PER_PARAMETER
    for k, start in enumerate(range(0, max(len(encoded), 1), step), 1):
        part = encoded[start : start + step]
        group.add_param(
            name if k == 1 else f"{name}{k}",
            desc=description,
            bytes_per_element=-1,
            bytes=b"".join(entry.ljust(width) for entry in part),
            dimensions=[width, len(part)],
        )


class C3DWriter:
    """Write a C3D file (floating point, Intel) a chunk of frames at a time.

    The header and parameters (labels, rate, units, frame count) are written
    on opening through the ``c3d`` package's :class:`c3d.Writer`; then
    :meth:`write` appends frames. NaN samples are written as invalid
    (residual -1, coordinates 0). Labels are written as UTF-8 bytes, each
    padded to the longest in bytes (C3D's standard asks for ASCII; readers
    that decode UTF-8, as ezc3d and the ``c3d`` package do, read any name
    back), and more than 255 of them continue in ``POINT:LABELS2``...

    Parameters
    ----------
    handle : binary file opened for writing
    marker_names : list of str
    frame_rate : float, Hz
    n_frames : int, the number of frames that will be written
    units : str, written to ``POINT:UNITS`` (values are converted to it)
    first_frame : int, the file's first frame number (1-based)
    """

    def __init__(
        self,
        handle,
        marker_names,
        frame_rate: float,
        n_frames: int,
        *,
        units: str = "mm",
        first_frame: int = 1,
    ):
        c3d = _c3d_package()
        self.handle = handle
        self.n_markers = len(marker_names)
        self.n_frames = int(n_frames)
        self.scale = length_unit_scale(units)
        self.written = 0
        writer = c3d.Writer(point_rate=float(frame_rate), point_units=units)
        group = writer.point_group
        _add_c3d_strings(group, "LABELS", "Point labels.", list(marker_names))
        nframes = self.n_frames
        group.set("USED", "Number of point samples", 2, "<H", self.n_markers)
        group.set("FRAMES", "Total frame count", 2, "<H", min(65535, nframes))
        if nframes >= 65535:
            group.set("LONG_FRAMES", "Total frame count", 4, "<f", np.float32(nframes))
        group.set("DATA_START", "First data block containing frame samples.", 2, "<H", 0)
        group.set("SCALE", "Point data scaling factor", 4, "<f", np.float32(-1.0))
        group.set("RATE", "Point data sample rate", 4, "<f", np.float32(frame_rate))
        group.add_str("UNITS", "Units used for point data measurements.", units, len(units))
        _add_c3d_strings(group, "DESCRIPTIONS", "Channel descriptions.", [""] * self.n_markers)
        analog = writer.analog_group
        analog.set("USED", "Analog channel count", 2, "<H", 0)
        analog.set("RATE", "Analog samples per second", 4, "<f", np.float32(0.0))
        writer.set_analog_scales(None)
        writer.set_analog_offsets(None)
        analog.add_str("DESCRIPTIONS", "Channel descriptions.", "", 1, 0)
        writer.set_start_frame(int(first_frame))
        writer._set_last_frame(int(first_frame) + nframes - 1)
        blocks = writer.parameter_blocks()
        writer.get("POINT:DATA_START").bytes = struct.pack("<H", 2 + blocks)
        writer._header.data_block = np.uint16(2 + blocks)
        writer._header.point_count = np.uint16(self.n_markers)
        writer._header.analog_count = np.uint16(0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "No analog data found in file"
            writer._write_metadata(handle)
        self._writer = writer

    def write(self, points: ArrayLike) -> None:
        """Append frames, ``(k, N, 3)`` float array in metres (NaN = missing)."""
        points = np.asarray(points, dtype=float)
        raw = np.zeros(points.shape[:2] + (4,), dtype="<f4")
        valid = np.isfinite(points).all(axis=2)
        raw[..., :3] = np.where(valid[..., None], points / self.scale, 0.0)
        raw[..., 3] = np.where(valid, 0.0, -1.0)
        self.handle.write(raw.tobytes())
        self.written += points.shape[0]

    def close(self) -> None:
        """Pad the last block; the frame count written must match the declared one."""
        if self.written != self.n_frames:
            raise ValueError(f"C3DWriter: {self.written} frames written but {self.n_frames} declared")
        extra = self.handle.tell() % 512
        if extra:
            self.handle.write(b"\x00" * (512 - extra))


def write_c3d(path: str | Path, capture: Capture, *, units: str = "mm") -> Path:
    """Write a capture's points to a C3D file with ezc3d (floating point, NaN = invalid).

    The first frame's number is ``round(start_time * frame_rate) + 1`` (when it
    is 1..65535; else 1); frames are evenly spaced (``capture.time`` is not written).

    Parameters
    ----------
    path : str or Path
    capture : Capture
    units : str
        Unit written to ``POINT:UNITS`` (the values are converted to it).
    """
    ezc3d = _ezc3d()
    scale = length_unit_scale(units)
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [capture.frame_rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(capture.marker_names)
    c3d.add_parameter("POINT", "UNITS", [units])
    first_frame = int(round(capture.start_time * capture.frame_rate))  # 0-based in ezc3d
    if 0 <= first_frame < 65535:
        c3d["header"]["points"]["first_frame"] = first_frame
    data = np.ones((4, capture.n_markers, capture.n_frames))
    data[:3] = (capture.points / scale).transpose(2, 1, 0)
    c3d["data"]["points"] = data
    path = Path(path)
    c3d.write(str(path))
    return path
