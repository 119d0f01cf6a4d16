"""The library behind the ``wcme stabilize`` command: stabilize a capture and write the result.

:func:`stabilize` estimates the rigid head motion of every frame of a
:class:`~wcme.capture.Capture` onto one of its frames; :func:`write_stabilized`
writes it as the command does (format in :data:`OUTPUT_FORMAT`). For captures
too long to hold, :func:`open_source` gives a :class:`Source` read a chunk of
frames at a time (C3D files are streamed) and :class:`OutputSet` writes the
outputs of one capture a chunk at a time, to temporary files moved into place
together. The command line itself (arguments, messages, exit codes, batches)
is :mod:`wcme.cli`.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import warnings
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from . import motion as _motion
from .baselines import fit_points
from .capture import (
    GRID_TOLERANCE,
    MESH_SUFFIXES,
    C3DStream,
    C3DWriter,
    Capture,
    TRCWriter,
    read_capture,
)
from .estimator import (
    DEFAULT_CHUNK_SIZE,
    ConvergenceWarning,
    estimate_with,
)
from .motion import BadFrameWarning, MotionEstimate
from .options import (
    DEFAULT_ACCELERATION,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_MIN_RIGID,
    DEFAULT_POWER,
    DEFAULT_TOL,
    WeightOptions,
    check_options,
)
from .sequence import estimate_sequence

#: Frames read and estimated per step; the memory of a run is bounded by this
#: (about 2 kB per frame for 41 markers), and progress is reported after each step.
DEFAULT_CHUNK_FRAMES = 2000

#: Largest capture ``--sequence`` accepts, in markers × frames: :func:`wcme.estimate_sequence`
#: holds the whole sequence in memory, about 270 bytes per marker per frame with its working
#: arrays (measured: 240 bytes over the input's 24 on 2,000 frames of 651 points), so this
#: is about 2.7 GB; for 41 markers, 243,902 frames (20 minutes at 200 fps).
SEQUENCE_MAX_SAMPLES = 10_000_000

#: Output files of one capture, by key of ``--formats``: the suffix added to OUT.
OUTPUT_SUFFIXES = {"npz": ".npz", "csv": "_pose.csv", "c3d": "_stabilized.c3d", "trc": "_stabilized.trc"}

#: How the members of OUT.npz are stored: uncompressed, as ``numpy.savez`` writes them. Deflate
#: (even at level 1) made the 41-marker archives of the streaming benchmark only 16 % smaller
#: and took nearly as long as the estimate itself; ``numpy.load`` reads either.
NPZ_COMPRESSION = zipfile.ZIP_STORED

#: Date of every member of OUT.npz (the earliest a zip file can hold), instead of the time of
#: writing, so that an archive depends only on the inputs and options.
NPZ_MEMBER_DATE = (1980, 1, 1, 0, 0, 0)

#: Length unit of the stabilized C3D and TRC files.
MARKER_FILE_UNITS = "mm"

#: Largest first frame number written to a C3D output (the header's 16-bit field; beyond it,
#: readers disagree on the parameter that continues it).
C3D_MAX_FIRST_FRAME = 65535

#: Frames absent from a capture's timeline are padded into its C3D output as invalid frames
#: unless the padded file would hold more than this many times the capture's frames.
C3D_MAX_GAP_RATIO = 10

OUTPUT_FORMAT = f"""\
output files (OUT is -o OUT for one capture; for several, -o is a folder and
OUT is FOLDER/<capture name without suffix>):
  OUT.npz (numpy archive; numpy.load(path) gives these named arrays)
    marker_names       (N,) str      marker names, in the order of every N axis
    frame_rate         ()  float     Hz
    time               (F,) float    seconds
    reference_frame    ()  int       frame the head motion is measured against
    pose_rotation      (F, 3, 3)     head pose: points[f] ~ reference @ R[f].T + t[f]
                                     (NaN for frames without a pose)
    pose_translation   (F, 3)        metres
    stabilized_points  (F, N, 3)     metres, the points with the head motion removed
                                     (mapped into the reference frame's pose); NaN = missing
    rigid_mask         (F, N) bool   markers used (classed rigid) in each frame's fit
    weights            (F, N)        final weight of each marker in the fit
    residuals          (F, N)        metres, distance to the reference after stabilizing
    floor_hit          (F,) bool     WCME stopped at its floor on the rigid set
    converged          (F,) bool     the weights settled before --max-iterations
    status             (F,) str      ok, floor hit, wild samples dropped, not converged,
                                     too few points, degenerate or scale mismatch
    method             ()  str       "wcme", "wcme_sequence" (--sequence) or "predefined"
    options            ()  str       JSON of the options used and the input file name
    summary            ()  str       JSON: number of frames of each status
  OUT_pose.csv (one row per frame)
    frame, time [s], rot x/y/z [deg] (extrinsic x-y-z Euler angles of the head pose),
    tran x/y/z [m], points used, floor hit, converged, status (empty pose cells for
    frames without a pose)
  OUT_stabilized.c3d, OUT_stabilized.trc
    the stabilized markers with the input's marker names and frame rate, in
    {MARKER_FILE_UNITS} (C3D: 32-bit float, missing = invalid; TRC: missing = empty cells);
    frame numbers round(time x rate) + 1, as the input's; frames absent from the
    capture's timeline (gaps in a CSV or TRC time column) are frames of invalid
    samples in the C3D, which holds only evenly spaced frames
  (OUT may end in .npz; the other files are written beside it. --formats picks a subset.)"""


# ---------------------------------------------------------------------------------------------
# Captures as a sequence of chunks


@dataclass
class Source:
    """A capture to stabilize: its description and a way to read its frames in chunks."""

    name: str  # file name, for labels
    marker_names: list
    frame_rate: float
    n_frames: int
    inputs: list  # the input files (never written)
    capture: Capture | None = None  # in memory, or None for a streamed C3D file
    stream_path: Path | None = None
    units: str | None = None
    start_time: float = 0.0  # seconds, of the first frame (a streamed C3D file's)

    def chunks(self, chunk_frames: int):
        """Yield ``(start, points (k, N, 3) metres, times (k,) s)`` in frame order."""
        if self.capture is not None:
            times = self.capture.times
            for start in range(0, self.n_frames, chunk_frames):
                stop = min(start + chunk_frames, self.n_frames)
                yield start, self.capture.points[start:stop], times[start:stop]
            return
        with C3DStream(self.stream_path, units=self.units) as stream:
            start = 0
            for points in stream.chunks(chunk_frames):
                times = stream.start_time + np.arange(start, start + len(points)) / self.frame_rate
                yield start, points, times
                start += len(points)

    def frame(self, index: int) -> np.ndarray:
        """The points of one frame, ``(N, 3)`` metres."""
        if self.capture is not None:
            return self.capture.points[index]
        for start, points, _ in self.chunks(DEFAULT_CHUNK_FRAMES):
            if start <= index < start + len(points):
                return points[index - start]
        raise ValueError(f"frame {index} is outside the capture")


def open_source(spec: str | Path, *, units: str | None = None, frame_rate: float | None = None) -> Source:
    """A :class:`Source` for a capture path (C3D files are streamed, others read whole)."""
    path = Path(spec)
    if path.suffix.lower() == ".c3d" and path.is_file():
        with C3DStream(path, units=units) as stream:
            return Source(
                name=stream.source,
                marker_names=stream.marker_names,
                frame_rate=stream.frame_rate,
                n_frames=stream.n_frames,
                inputs=[path],
                stream_path=path,
                units=units,
                start_time=stream.start_time,
            )
    capture = read_capture(spec, units=units, frame_rate=frame_rate)
    inputs = input_files(spec)
    return Source(
        name=capture.source,
        marker_names=capture.marker_names,
        frame_rate=capture.frame_rate,
        n_frames=capture.n_frames,
        inputs=inputs,
        capture=capture,
    )


def input_files(spec: str | Path) -> list[Path]:
    """The files a capture path reads: the file, or a folder's / glob pattern's mesh files."""
    path = Path(spec)
    if path.is_dir():
        return [p for p in path.iterdir() if p.suffix.lower() in MESH_SUFFIXES]
    if any(char in str(spec) for char in "*?[") and not path.exists():
        import glob

        return [Path(p) for p in glob.glob(str(spec))]
    return [path]


# ---------------------------------------------------------------------------------------------
# Estimation


def estimate_chunk(
    reference,
    points,
    *,
    predefined_indices,
    options: WeightOptions,
    sequence=False,
    chunk_frames=None,
    progress=None,
) -> MotionEstimate:
    """The motion of ``points`` (F, N, 3): WCME, the sequence method or the predefined fit.

    ``options``: the weight loop's options, checked once by the caller
    (:func:`wcme.options.check_options`). Bad frames get their status (the
    warnings are the caller's summary).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.simplefilter("ignore", BadFrameWarning)
        if predefined_indices is not None:
            return fit_points(reference, points, predefined_indices, on_bad_frame="status")
        if sequence:
            return estimate_sequence(
                reference,
                points,
                power=options.power,
                min_rigid=options.min_rigid,
                max_iterations=options.max_iterations,
                tol=options.tol,
                acceleration=options.acceleration,
            )
        chunk_size = DEFAULT_CHUNK_SIZE if chunk_frames is None else chunk_frames
        return estimate_with(reference, points, options, chunk_size=chunk_size, progress=progress or False)


def check_sequence_size(n_frames: int, n_markers: int, name: str) -> None:
    """Refuse ``--sequence`` on a capture beyond :data:`SEQUENCE_MAX_SAMPLES` markers × frames."""
    if n_frames * n_markers > SEQUENCE_MAX_SAMPLES:
        raise ValueError(
            f"{name}: --sequence holds the whole capture in memory and {n_frames} frames x "
            f"{n_markers} markers is more than the {SEQUENCE_MAX_SAMPLES:,} it accepts (about "
            f"{SEQUENCE_MAX_SAMPLES * 270 / 1e9:.1f} GB); split the capture, or stabilize it "
            "frame by frame without --sequence"
        )


def stabilize(
    capture: Capture,
    *,
    reference_frame: int = 0,
    power: float = DEFAULT_POWER,
    min_rigid: int | float = DEFAULT_MIN_RIGID,
    predefined: list[str] | None = None,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    tol: float = DEFAULT_TOL,
    chunk_frames: int = DEFAULT_CHUNK_FRAMES,
    progress: Callable[[int], None] | None = None,
    sequence: bool = False,
    acceleration: str = DEFAULT_ACCELERATION,
) -> MotionEstimate:
    """Estimate the head motion of every frame of a capture onto one of its frames.

    Parameters
    ----------
    capture : Capture
    reference_frame : int
        Index of the frame the motion is measured against (the paper: 0).
    power, min_rigid, max_iterations, tol, acceleration : see :func:`wcme.estimate`
    predefined : list of str, optional
        Fit by least squares on these markers instead of WCME.
    chunk_frames : int
        Frames :func:`wcme.estimate` works on at once (its ``chunk_size``).
    progress : callable, optional
        Called as ``progress(n)`` with the number of frames just finished.
    sequence : bool
        Use :func:`wcme.estimate_sequence` (the rigid points chosen from the
        whole sequence; it holds the whole capture in memory, and captures
        beyond :data:`SEQUENCE_MAX_SAMPLES` markers × frames are refused).

    Returns
    -------
    MotionEstimate covering every frame (``reference ≈ points[f] @ R.T + t``),
    with each frame's ``status``.
    """
    n_frames = capture.n_frames
    reference_frame = check_reference_frame(reference_frame, capture.points, n_frames, "reference frame")
    if int(chunk_frames) < 1:
        raise ValueError(f"chunk_frames={chunk_frames} must be at least 1")
    options = check_options(
        power=power, min_rigid=min_rigid, max_iterations=max_iterations, tol=tol, acceleration=acceleration
    )
    if sequence:
        check_sequence_size(n_frames, capture.n_markers, capture.source or "the capture")
    reference = drop_wild_reference_samples(
        capture.points[reference_frame], capture.marker_names, capture.source
    )
    indices = None if predefined is None else capture.marker_indices(list(predefined))
    done = [0]

    def finished(count, total):
        if progress is not None:
            progress(count - done[0])
        done[0] = count

    result = estimate_chunk(
        reference,
        capture.points,
        predefined_indices=indices,
        options=options,
        sequence=sequence,
        chunk_frames=int(chunk_frames),
        progress=finished,
    )
    if done[0] < n_frames:  # the sequence method and the predefined fit report at the end
        finished(n_frames, n_frames)
    return result


#: A reference-frame sample farther from the median point of the reference than this many
#: times the median distance of the reference's points from it is a wild sample (such as a
#: 1e10 glitch) and is left out of the reference; markers of a face or a body lie within a
#: few median distances.
REFERENCE_WILD_FACTOR = 10.0


def drop_wild_reference_samples(
    reference, marker_names, name: str = "", *, factor: float = REFERENCE_WILD_FACTOR
) -> np.ndarray:
    """The reference frame, ``(N, 3)``, with its wild samples set to NaN (missing), with a warning.

    A wild sample in the reference frame would otherwise be the reference
    itself: every other frame would disagree with it there, and the reference
    frame, fitted to itself, could come out degenerate. Left out, it is a
    marker missing from the reference; the reference frame's pose is then the
    identity, as it is by definition. A sample is wild when its distance from
    the coordinate-wise median of the finite points exceeds ``factor`` times
    their median distance from it (:data:`REFERENCE_WILD_FACTOR`).
    """
    reference = np.array(reference, dtype=float)
    finite = np.isfinite(reference).all(axis=1)
    if finite.sum() < 4:
        return reference
    with np.errstate(all="ignore"):
        centre = np.median(reference[finite], axis=0)
        distance = np.linalg.norm(reference - centre, axis=1)
        typical = float(np.median(distance[finite]))
        wild = finite & ~(distance <= factor * typical)
    if typical > 0 and wild.any() and finite.sum() - wild.sum() >= 3:
        shown = ", ".join(str(marker_names[n]) for n in np.flatnonzero(wild)[:5])
        warnings.warn(
            f"{name + ': ' if name else ''}marker(s) {shown} of the reference frame lie more than "
            f"{factor:g} times the median distance from the other markers (wild samples); they are "
            "left out of the reference, so no frame's fit uses them",
            UserWarning,
            stacklevel=2,
        )
        reference[wild] = np.nan
    return reference


def check_reference_frame(reference_frame, points_of, n_frames, label) -> int:
    """The reference frame index (negative counts from the end), checked to be in range and usable.

    ``points_of`` is an (F, N, 3) array or a function giving the (N, 3) frame.
    """
    if isinstance(reference_frame, (bool, np.bool_)) or int(reference_frame) != reference_frame:
        raise ValueError(f"{label} {reference_frame!r} must be a whole frame number")
    if not -n_frames <= int(reference_frame) < n_frames:
        raise ValueError(
            f"{label} {reference_frame} is outside the capture's {n_frames} frames (0..{n_frames - 1})"
        )
    index = int(reference_frame) % n_frames
    frame = points_of(index) if callable(points_of) else points_of[index]
    usable = int(np.isfinite(frame).all(axis=1).sum())
    if usable < 3:
        raise ValueError(
            f"{label} {reference_frame}: frame {index} has only {usable} usable "
            "markers (at least 3 are needed); choose a frame where the markers are "
            "visible"
        )
    return index


def frame_range(result: MotionEstimate, start: int, stop: int) -> MotionEstimate:
    """The estimate of frames ``start:stop`` only (every per-frame array sliced)."""
    sliced = {}
    for item in fields(MotionEstimate):
        value = getattr(result, item.name)
        sliced[item.name] = value[start:stop] if isinstance(value, np.ndarray) else value
    return MotionEstimate(**sliced)


# ---------------------------------------------------------------------------------------------
# Outputs


def frame_timeline(source: Source, *, warn: bool = True) -> tuple[int, np.ndarray | None]:
    """Frame numbers of a capture on an evenly spaced timeline, for the C3D and TRC outputs.

    Returns ``(first_frame, positions)``: the frame number of the first frame
    (``round(time * rate) + 1``, so a capture starting at 2 s at 50 Hz starts
    at frame 101, as in C3D files), and each frame's place on the grid of
    ``1 / frame_rate`` steps from the first one, ``(F,)`` int, or None when
    the frames are consecutive (no gaps). A C3D file holds evenly spaced
    frames only: frames left out of a capture (a CSV or TRC with gaps in its
    time column) are written to it as frames of invalid samples, so its
    timeline agrees with the other outputs; times off that grid cannot be
    written to C3D and its frames are then consecutive (a warning says so).
    A first frame outside 1..65535 (negative or Unix times) becomes 1,
    with a warning; the times themselves are in the npz, CSV and TRC outputs.
    A timeline more than :data:`C3D_MAX_GAP_RATIO` times as long as the
    capture's frame count (a stray time far from the others) is not padded:
    the frames are then consecutive, with a warning. ``warn=False``: no
    warnings (when no C3D output is written).
    """
    rate = source.frame_rate
    times = source.capture.times if source.capture is not None else None
    start = float(times[0]) if times is not None and len(times) else source.start_time
    first_frame = int(round(start * rate)) + 1
    if not 1 <= first_frame <= C3D_MAX_FIRST_FRAME:
        if warn:
            warnings.warn(
                f"{source.name}: the first frame is at {start:g} s, which is frame {first_frame} at "
                f"{rate:g} Hz, outside the C3D output's first frame numbers (1 to "
                f"{C3D_MAX_FIRST_FRAME}); it starts at "
                "frame 1 (the times are in the npz, CSV and TRC outputs)",
                UserWarning,
                stacklevel=2,
            )
        first_frame = 1
    if times is None or len(times) < 2:
        return first_frame, None
    steps = (times - times[0]) * rate
    positions = np.round(steps).astype(np.int64)
    off_grid = np.abs(steps - positions).max() > GRID_TOLERANCE or np.any(np.diff(positions) < 1)
    sparse = not off_grid and positions[-1] + 1 > C3D_MAX_GAP_RATIO * len(times)
    if off_grid or sparse:
        if warn:
            why = (
                f"its frame times are not on an even grid of 1/{rate:g} s, which is all C3D holds"
                if off_grid
                else f"its frames span {positions[-1] + 1:,} frame intervals, more than "
                f"{C3D_MAX_GAP_RATIO} times its {len(times):,} frames, too sparse to pad"
            )
            warnings.warn(
                f"{source.name}: {why}; the C3D output has its frames one after another (the "
                "times are in the npz, CSV and TRC outputs)",
                UserWarning,
                stacklevel=2,
            )
        return first_frame, None
    if positions[-1] + 1 == len(times):
        return first_frame, None
    return first_frame, positions


def output_paths(out: str | Path, formats: tuple[str, ...] = tuple(OUTPUT_SUFFIXES)) -> dict:
    """The output paths for ``-o OUT`` by format key: ``OUT.npz``, ``OUT_pose.csv``, ..."""
    out = Path(out)
    stem = out.with_suffix("") if out.suffix == ".npz" else out
    return {key: stem.with_name(stem.name + OUTPUT_SUFFIXES[key]) for key in formats}


def check_outputs(paths: dict, inputs: list, *, force: bool) -> None:
    """Refuse outputs that are inputs, symbolic links, or existing files (without ``force``).

    Raises
    ------
    ValueError
        Naming the first output that may not be written and what to do.
    """
    resolved_inputs = set()
    for item in inputs:
        with contextlib.suppress(OSError):
            resolved_inputs.add(Path(item).resolve())
    for path in paths:
        path = Path(path)
        if path.is_symlink():
            raise ValueError(
                f"{path} is a symbolic link; outputs are never written through "
                "links, so remove it or choose another -o"
            )
        if path.resolve() in resolved_inputs or any(
            path.exists() and _same_file(path, item) for item in inputs
        ):
            raise ValueError(
                f"{path} is an input of this run; choose another -o so the capture is not overwritten"
            )
        if path.exists() and not force:
            raise ValueError(f"{path} exists; pass --force to replace it, or choose another -o")
        if path.exists() and not path.is_file():
            raise ValueError(f"{path} exists and is not a file; choose another -o")


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _umask() -> int:
    """The process's umask (read by setting it and putting it back)."""
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def _temporary(folder, prefix, suffix) -> tuple[int, Path]:
    """A new temporary file (``mkstemp``) with the permissions the umask gives a new file.

    ``mkstemp`` creates files readable by their owner only (0600); outputs moved
    into place from it would keep that.
    """
    handle, path = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=folder)
    os.fchmod(handle, 0o666 & ~_umask())
    return handle, Path(path)


class _NpyColumn:
    """One array of the archive, written a chunk of frames at a time to a temporary .npy file."""

    def __init__(self, folder, name, dtype, shape):
        self.name = name
        self.dtype = np.dtype(dtype)
        self.shape = tuple(shape)
        handle, self.path = _temporary(folder, f".{name}.", ".npy.part")
        self.handle = os.fdopen(handle, "wb")
        np.lib.format.write_array_header_2_0(
            self.handle,
            {"descr": np.lib.format.dtype_to_descr(self.dtype), "fortran_order": False, "shape": self.shape},
        )
        self.written = 0

    def write(self, values):
        values = np.ascontiguousarray(values, dtype=self.dtype)
        self.handle.write(values.tobytes())
        self.written += values.shape[0]


def _archive_member(name: str) -> zipfile.ZipInfo:
    """The entry of array ``name`` in OUT.npz, dated :data:`NPZ_MEMBER_DATE` so that the same
    inputs and options give the same bytes (in any process, on any machine, at any time)."""
    member = zipfile.ZipInfo(name + ".npy", date_time=NPZ_MEMBER_DATE)
    member.compress_type = NPZ_COMPRESSION
    return member


class OutputSet:
    """The output files of one capture, written to temporary files and moved into place together.

    Parameters
    ----------
    paths : dict of format key -> final Path (see :func:`output_paths`)
    source : Source
    reference_frame : int
    method : str
    options : dict
    """

    def __init__(self, paths, source: Source, *, reference_frame: int, method: str, options: dict):
        self.paths = {key: Path(path) for key, path in paths.items()}
        self.source = source
        self.n_frames = source.n_frames
        n_markers = len(source.marker_names)
        self.temporary = {}  # key -> temporary Path
        self.handles = {}
        self.columns = {}
        self.meta = dict(reference_frame=reference_frame, method=method, options=options)
        self.summary: dict = {}
        self.first_frame, self.positions = (1, None)
        if "c3d" in self.paths or "trc" in self.paths:
            self.first_frame, self.positions = frame_timeline(source, warn="c3d" in self.paths)
        c3d_frames = self.n_frames if self.positions is None else int(self.positions[-1]) + 1
        if "c3d" in self.paths and c3d_frames > self.n_frames:
            warnings.warn(
                f"{source.name}: {c3d_frames - self.n_frames} frames are absent from its timeline; "
                "the C3D output (evenly spaced frames) holds them as frames of invalid samples",
                UserWarning,
                stacklevel=2,
            )
        for path in self.paths.values():
            path.parent.mkdir(parents=True, exist_ok=True)
        try:
            for key, path in self.paths.items():
                if key == "npz":
                    f, n = self.n_frames, n_markers
                    status_dtype = f"<U{max(len(s) for s in _motion.STATUSES)}"
                    spec = dict(
                        time=("f8", (f,)),
                        pose_rotation=("f8", (f, 3, 3)),
                        pose_translation=("f8", (f, 3)),
                        stabilized_points=("f8", (f, n, 3)),
                        rigid_mask=("?", (f, n)),
                        weights=("f8", (f, n)),
                        residuals=("f8", (f, n)),
                        floor_hit=("?", (f,)),
                        converged=("?", (f,)),
                        status=(status_dtype, (f,)),
                    )
                    for name, (dtype, shape) in spec.items():
                        self.columns[name] = _NpyColumn(path.parent, name, dtype, shape)
                    continue
                handle, self.temporary[key] = _temporary(path.parent, f".{path.name}.", ".part")
                if key == "csv":
                    self.handles[key] = os.fdopen(handle, "w", newline="", encoding="utf-8")
                elif key == "trc":
                    self.handles[key] = os.fdopen(handle, "w", encoding="utf-8")
                    self.trc = TRCWriter(
                        self.handles[key],
                        path.name,
                        source.marker_names,
                        source.frame_rate,
                        self.n_frames,
                        units=MARKER_FILE_UNITS,
                        first_frame=self.first_frame,
                    )
                elif key == "c3d":
                    self.handles[key] = os.fdopen(handle, "wb")
                    self.c3d = C3DWriter(
                        self.handles[key],
                        source.marker_names,
                        source.frame_rate,
                        c3d_frames,
                        units=MARKER_FILE_UNITS,
                        first_frame=self.first_frame,
                    )
        except BaseException:
            self.abort()
            raise
        self._csv_header = True

    def write(self, start, points, times, result: MotionEstimate) -> None:
        """Append the outputs of frames ``start ...`` (their points, times and estimate)."""
        stabilized = result.compensate(points)
        rotation, translation = result.pose()
        if self.columns:
            values = dict(
                time=times,
                pose_rotation=rotation,
                pose_translation=translation,
                stabilized_points=stabilized,
                rigid_mask=result.rigid,
                weights=result.weights,
                residuals=result.residuals,
                floor_hit=result.floor_hit,
                converged=result.converged,
                status=result.status,
            )
            for name, column in self.columns.items():
                column.write(values[name])
        if "csv" in self.handles:
            table = result.pose_table()
            table.index = pd.RangeIndex(start, start + len(table), name="frame")
            table.insert(0, "time [s]", [repr(t) for t in np.asarray(times, float).tolist()])  # in full
            table["floor hit"] = result.floor_hit
            table["converged"] = result.converged
            table["status"] = result.status
            table.to_csv(self.handles["csv"], float_format="%.9g", header=self._csv_header)
            self._csv_header = False
        stop = start + len(points)
        positions = np.arange(start, stop) if self.positions is None else self.positions[start:stop]
        if "trc" in self.handles:
            self.trc.write(stabilized, times, frames=self.first_frame + positions)
        if "c3d" in self.handles:
            self._write_c3d(stabilized, positions)
        for name, count in result.summary().items():
            self.summary[name] = self.summary.get(name, 0) + count

    def _write_c3d(self, stabilized, positions) -> None:
        """Append frames to the C3D output at their ``positions``; frames between are invalid."""
        breaks = np.flatnonzero(np.diff(positions) != 1) + 1
        for run_start, run_stop in zip(np.r_[0, breaks], np.r_[breaks, len(positions)]):
            gap = int(positions[run_start]) - self.c3d.written
            while gap > 0:  # frames absent from the capture, a chunk at a time
                count = min(gap, DEFAULT_CHUNK_FRAMES)
                self.c3d.write(np.full((count, stabilized.shape[1], 3), np.nan))
                gap -= count
            self.c3d.write(stabilized[run_start:run_stop])

    def commit(self) -> list:
        """Finish every file and move them all into place; returns the final paths."""
        try:
            if "c3d" in self.handles:
                self.c3d.close()
            for handle in self.handles.values():
                handle.flush()
                os.fsync(handle.fileno())
                handle.close()
            if self.columns:
                self._write_archive()
            for key in self.paths:
                os.replace(self.temporary[key], self.paths[key])
        except BaseException:
            self.abort()
            raise
        self._remove_columns()
        return list(self.paths.values())

    def _write_archive(self) -> None:
        """Write the npz archive to a temporary file, registered before it is written: abort()
        removes it if the archive cannot be finished, and close() moves it into place."""
        path = self.paths["npz"]
        handle, temporary = _temporary(path.parent, f".{path.name}.", ".part")
        os.close(handle)
        self.temporary["npz"] = temporary
        for column in self.columns.values():
            column.handle.close()
            if column.written != column.shape[0]:
                raise ValueError(
                    f"internal: {column.written} of {column.shape[0]} frames written to {column.name}"
                )
        scalars = dict(
            marker_names=np.array(self.source.marker_names, dtype=str),
            frame_rate=np.float64(self.source.frame_rate),
            reference_frame=np.int64(self.meta["reference_frame"]),
            method=np.array(self.meta["method"]),
            options=np.array(json.dumps(self.meta["options"], sort_keys=True)),
            summary=np.array(json.dumps(self.summary)),
        )
        with zipfile.ZipFile(temporary, "w", compression=NPZ_COMPRESSION, allowZip64=True) as archive:
            for name, value in scalars.items():
                with archive.open(_archive_member(name), "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, value, allow_pickle=False)
            for name, column in self.columns.items():
                with (
                    column.path.open("rb") as data,
                    archive.open(_archive_member(name), "w", force_zip64=True) as member,
                ):
                    shutil.copyfileobj(data, member, 1 << 20)

    def _remove_columns(self):
        for column in self.columns.values():
            with contextlib.suppress(OSError):
                column.handle.close()
            with contextlib.suppress(OSError):
                column.path.unlink()

    def abort(self) -> None:
        """Close and delete every temporary file (the final paths are left as they were)."""
        for handle in self.handles.values():
            with contextlib.suppress(OSError, ValueError):
                handle.close()
        for temporary in self.temporary.values():
            with contextlib.suppress(OSError):
                temporary.unlink()
        self._remove_columns()


def write_stabilized(
    out: str | Path,
    capture: Capture,
    result: MotionEstimate,
    *,
    reference_frame: int,
    options: dict,
    formats: tuple[str, ...] = tuple(OUTPUT_SUFFIXES),
    force: bool = False,
) -> list:
    """Write a :func:`stabilize` result in the format of :data:`OUTPUT_FORMAT`; returns the paths."""
    source = Source(
        name=capture.source or "the capture",  # a label for its warnings
        marker_names=capture.marker_names,
        frame_rate=capture.frame_rate,
        n_frames=capture.n_frames,
        inputs=[],
        capture=capture,
    )
    paths = output_paths(out, formats)
    check_outputs(paths.values(), [], force=force)
    outputs = OutputSet(
        paths,
        source,
        reference_frame=reference_frame % capture.n_frames,
        method=result.method,  # "wcme", "wcme_sequence" or "predefined", as the command records it
        options=options,
    )
    try:
        outputs.write(0, capture.points, capture.times, result)
    except BaseException:
        outputs.abort()
        raise
    return outputs.commit()
