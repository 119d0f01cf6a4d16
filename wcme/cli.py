"""The ``wcme`` command: stabilise captures of your own with WCME.

    python -m wcme stabilize CAPTURE [CAPTURE ...] -o OUT [options]
    python -m wcme info CAPTURE

``stabilize`` reads any capture :func:`wcme.read_capture` supports (C3D files
a chunk of frames at a time, so an hour of capture needs the memory of one
chunk), estimates the rigid head motion of every frame onto a reference frame
with :func:`wcme.estimate` (or a least-squares fit on a predefined marker
set), and writes the result (format in :data:`OUTPUT_FORMAT`). Every frame
gets a status (:data:`wcme.motion.STATUSES`); frames that cannot be fitted get
a NaN pose and are counted in the summary, or stop the run with
``--on-bad-frame fail``.

Files are never overwritten without ``--force``, an input of the run (any
capture's file, also in a batch) never, even with it, and a symbolic link in
place of an output is refused. Every output of one capture is written to a
temporary file beside its final name (with the permissions the umask gives)
and moved into place (``os.replace``) only when all of them are complete, so
a failed, interrupted (Ctrl-C) or terminated (SIGTERM, SIGHUP) run leaves the
previous outputs (or none) and no partial files.

Times are written in full precision, and the stabilised C3D and TRC keep the
capture's timeline (:func:`frame_timeline`): frame numbers from
``round(time * rate) + 1``, frames absent from the timeline written to the
C3D as frames of invalid samples. A wild sample in the reference frame is
left out of the reference (:func:`drop_wild_reference_samples`). Warnings
print as one line ``wcme stabilize: warning: ...``.

Bad input ends the command with exit status 1 and a one-line reason on
stderr; so does a capture in which no frame besides the reference got a
pose (its outputs are written). ``docs/stabilize.md`` lists how odd and
damaged files are treated.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import uuid
import warnings
import zipfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__
from . import motion as _motion
from .baselines import fit_points
from .capture import (
    FILE_SUFFIXES,
    GRID_TOLERANCE,
    LENGTH_UNITS,
    MESH_SUFFIXES,
    READERS,
    C3DStream,
    C3DWriter,
    Capture,
    TRCWriter,
    length_unit_scale,
    read_capture,
)
from .estimator import (
    ACCELERATIONS,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_TOL,
    ConvergenceWarning,
    check_min_rigid,
    check_options,
    estimate,
)
from .motion import BadFrameWarning, MotionEstimate, resolve_count
from .sequence import estimate_sequence

PROGRAM = "wcme"

#: Frames read and estimated per step; the memory of a run is bounded by this
#: (about 2 kB per frame for 41 markers), and progress is reported after each step.
DEFAULT_CHUNK_FRAMES = 2000

#: Largest capture ``--sequence`` accepts, in markers × frames: :func:`wcme.estimate_sequence`
#: holds the whole sequence in memory, about 270 bytes per marker per frame with its working
#: arrays (measured: 240 bytes over the input's 24 on 2,000 frames of 651 points), so this
#: is about 2.7 GB; for 41 markers, 243,902 frames (20 minutes at 200 fps).
SEQUENCE_MAX_SAMPLES = 10_000_000

#: How the weight loop runs unless ``--acceleration`` says otherwise: the plain loop, because
#: on the AnimFace clips the accelerated loop ends on other rigid sets in some frames (see
#: ``acceleration`` of :func:`wcme.estimate`).
DEFAULT_ACCELERATION = "none"

#: Output files of one capture, by key of ``--formats``: the suffix added to OUT.
OUTPUT_SUFFIXES = {"npz": ".npz", "csv": "_pose.csv", "c3d": "_stabilised.c3d", "trc": "_stabilised.trc"}

#: How the members of OUT.npz are stored: uncompressed, as ``numpy.savez`` writes them. Deflate
#: (even at level 1) made the 41-marker archives of the streaming benchmark only 16 % smaller
#: and took nearly as long as the estimate itself; ``numpy.load`` reads either.
NPZ_COMPRESSION = zipfile.ZIP_STORED

#: Date of every member of OUT.npz (the earliest a zip file can hold), instead of the time of
#: writing, so that an archive depends only on the inputs and options.
NPZ_MEMBER_DATE = (1980, 1, 1, 0, 0, 0)

#: Length unit of the stabilised C3D and TRC files.
MARKER_FILE_UNITS = "mm"

#: Largest first frame number written to a C3D output (the header's 16-bit field; beyond it,
#: readers disagree on the parameter that continues it).
C3D_MAX_FIRST_FRAME = 65535

#: Frames absent from a capture's timeline are padded into its C3D output as invalid frames
#: unless the padded file would hold more than this many times the capture's frames.
C3D_MAX_GAP_RATIO = 10

#: Seconds ``--scheduler`` waits for the Dask scheduler to answer before giving up.
CLUSTER_CONNECT_SECONDS = 30

#: ``--on-bad-frame`` choices.
ON_BAD_FRAME = ("skip", "fail")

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
    stabilised_points  (F, N, 3)     metres, the points with the head motion removed
                                     (mapped into the reference frame's pose); NaN = missing
    rigid_mask         (F, N) bool   markers used (classed rigid) in each frame's fit
    weights            (F, N)        final weight of each marker in the fit
    residuals          (F, N)        metres, distance to the reference after stabilising
    floor_hit          (F,) bool     WCME stopped at its floor on the rigid set
    converged          (F,) bool     the weights settled before --max-iterations
    status             (F,) str      ok, floor hit, wild samples dropped, not converged,
                                     too few points, degenerate or scale mismatch
    method             ()  str       "wcme" or "predefined"
    options            ()  str       JSON of the options used and the input file name
    summary            ()  str       JSON: number of frames of each status
  OUT_pose.csv (one row per frame)
    frame, time [s], rot x/y/z [deg] (extrinsic x-y-z Euler angles of the head pose),
    tran x/y/z [m], points used, floor hit, converged, status (empty pose cells for
    frames without a pose)
  OUT_stabilised.c3d, OUT_stabilised.trc
    the stabilised markers with the input's marker names and frame rate, in
    {MARKER_FILE_UNITS} (C3D: 32-bit float, missing = invalid; TRC: missing = empty cells);
    frame numbers round(time x rate) + 1, as the input's; frames absent from the
    capture's timeline (gaps in a CSV or TRC time column) are frames of invalid
    samples in the C3D, which holds only evenly spaced frames
  (OUT may end in .npz; the other files are written beside it. --formats picks a subset.)"""


# ---------------------------------------------------------------------------------------------
# Captures as a sequence of chunks


@dataclass
class Source:
    """A capture to stabilise: its description and a way to read its frames in chunks."""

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


def output_stem(spec: str | Path) -> str:
    """The name a capture's outputs start with in a folder: the file's stem, a folder's name,
    or a glob pattern's stem without its wildcards (``frame*.obj`` -> ``frame``)."""
    path = Path(spec)
    if path.is_dir() or not path.suffix:
        name = path.name
    else:
        name = path.stem
    if any(char in str(spec) for char in "*?[") and not path.exists():
        name = re.sub(r"\[[^\]]*\]|[*?\[\]]", "", name).strip("_-. ") or path.parent.name or "meshes"
    return name


def expand_inputs(specs: list[str]) -> list:
    """The captures named on the command line: a folder of capture files gives each of them;
    a folder of meshes (or a glob pattern) is one mesh sequence."""
    captures = []
    for spec in specs:
        path = Path(spec)
        if path.is_dir():
            files = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in READERS)
            if files:
                captures.extend(str(p) for p in files)
                continue
        captures.append(str(spec))
    return captures


# ---------------------------------------------------------------------------------------------
# Estimation


def _estimate_chunk(
    reference,
    points,
    *,
    predefined_indices,
    power,
    min_rigid,
    max_iterations,
    tol,
    acceleration="none",
    sequence=False,
    chunk_frames=None,
    progress=None,
) -> MotionEstimate:
    """The motion of ``points`` (F, N, 3): WCME, the sequence method or the predefined fit.

    Bad frames get their status (the warnings are the caller's summary).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.simplefilter("ignore", BadFrameWarning)
        if predefined_indices is not None:
            return fit_points(reference, points, predefined_indices, on_bad_frame="status")
        options = dict(
            power=power,
            min_rigid=min_rigid,
            max_iterations=max_iterations,
            tol=tol,
            acceleration=acceleration,
        )
        if sequence:
            return estimate_sequence(reference, points, **options)
        if chunk_frames is not None:
            options["chunk_size"] = chunk_frames
        return estimate(reference, points, progress=progress or False, **options)


def check_sequence_size(n_frames: int, n_markers: int, name: str) -> None:
    """Refuse ``--sequence`` on a capture beyond :data:`SEQUENCE_MAX_SAMPLES` markers × frames."""
    if n_frames * n_markers > SEQUENCE_MAX_SAMPLES:
        raise ValueError(
            f"{name}: --sequence holds the whole capture in memory and {n_frames} frames x "
            f"{n_markers} markers is more than the {SEQUENCE_MAX_SAMPLES:,} it accepts (about "
            f"{SEQUENCE_MAX_SAMPLES * 270 / 1e9:.1f} GB); split the capture, or stabilise it "
            "frame by frame without --sequence"
        )


def stabilise(
    capture: Capture,
    *,
    reference_frame: int = 0,
    power: float = 2.0,
    min_rigid: int | float = 0.1,
    predefined: list[str] | None = None,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    tol: float = DEFAULT_TOL,
    chunk_frames: int = DEFAULT_CHUNK_FRAMES,
    progress: Callable[[int], None] | None = None,
    sequence: bool = False,
    acceleration: str = "none",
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
    reference_frame = _check_reference_frame(reference_frame, capture.points, n_frames, "reference frame")
    if int(chunk_frames) < 1:
        raise ValueError(f"chunk_frames={chunk_frames} must be at least 1")
    if acceleration not in ACCELERATIONS:
        raise ValueError(f"acceleration={acceleration!r} is not known; use one of {ACCELERATIONS}")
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

    result = _estimate_chunk(
        reference,
        capture.points,
        predefined_indices=indices,
        power=power,
        min_rigid=min_rigid,
        max_iterations=max_iterations,
        tol=tol,
        acceleration=acceleration,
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


def _check_reference_frame(reference_frame, points_of, n_frames, label) -> int:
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
                        stabilised_points=("f8", (f, n, 3)),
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
        stabilised = result.compensate(points)
        rotation, translation = result.pose()
        if self.columns:
            values = dict(
                time=times,
                pose_rotation=rotation,
                pose_translation=translation,
                stabilised_points=stabilised,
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
            self.trc.write(stabilised, times, frames=self.first_frame + positions)
        if "c3d" in self.handles:
            self._write_c3d(stabilised, positions)
        for name, count in result.summary().items():
            self.summary[name] = self.summary.get(name, 0) + count

    def _write_c3d(self, stabilised, positions) -> None:
        """Append frames to the C3D output at their ``positions``; frames between are invalid."""
        breaks = np.flatnonzero(np.diff(positions) != 1) + 1
        for run_start, run_stop in zip(np.r_[0, breaks], np.r_[breaks, len(positions)]):
            gap = int(positions[run_start]) - self.c3d.written
            while gap > 0:  # frames absent from the capture, a chunk at a time
                count = min(gap, DEFAULT_CHUNK_FRAMES)
                self.c3d.write(np.full((count, stabilised.shape[1], 3), np.nan))
                gap -= count
            self.c3d.write(stabilised[run_start:run_stop])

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
                self.temporary["npz"] = self._write_archive()
            for key in self.paths:
                os.replace(self.temporary[key], self.paths[key])
        except BaseException:
            self.abort()
            raise
        self._remove_columns()
        return list(self.paths.values())

    def _write_archive(self) -> Path:
        path = self.paths["npz"]
        handle, temporary = _temporary(path.parent, f".{path.name}.", ".part")
        os.close(handle)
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
        return Path(temporary)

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


def write_stabilised(
    out: str | Path,
    capture: Capture,
    result: MotionEstimate,
    *,
    reference_frame: int,
    options: dict,
    formats: tuple[str, ...] = tuple(OUTPUT_SUFFIXES),
    force: bool = False,
) -> list:
    """Write a :func:`stabilise` result in the format of :data:`OUTPUT_FORMAT`; returns the paths."""
    source = Source(
        name=capture.source,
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
        method="wcme" if result.method == "wcme" else "predefined",
        options=options,
    )
    try:
        outputs.write(0, capture.points, capture.times, result)
    except BaseException:
        outputs.abort()
        raise
    return outputs.commit()


# ---------------------------------------------------------------------------------------------
# Command line


def _min_rigid(text: str):
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is neither a count (e.g. 5) nor a fraction (e.g. 0.1)"
        ) from None


def _marker_list(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise argparse.ArgumentTypeError(
            f"{', '.join(repeated)} given more than once; name each marker of the rigid set once"
        )
    if len(names) < 3:
        raise argparse.ArgumentTypeError(
            f"{len(names)} marker(s) given; a rigid fit needs at least 3, comma separated"
        )
    return names


def _formats(text: str) -> list[str]:
    names = [name.strip().lower() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in OUTPUT_SUFFIXES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"{text!r}: choose from {','.join(OUTPUT_SUFFIXES)}")
    return list(dict.fromkeys(names))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROGRAM,
        description="Weight Compensated Motion Estimation (WCME) for facial captures.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    statuses = ", ".join(_motion.STATUSES)
    stabilize = commands.add_parser(
        "stabilize",
        aliases=["stabilise"],
        help="remove the rigid head motion from captures",
        description="Read captures, estimate the head pose of every frame with WCME (or a "
        "predefined marker set), and write the pose, the stabilised points and the "
        "rigid mask. Captures: Maya ASCII (.ma, animCurveTL marker curves), C3D "
        "(streamed a chunk at a time), TRC, CSV (columns <marker>_x,_y,_z; optional "
        "time in s; '# units: mm' and '# frame_rate: 60' lines), or a folder / glob "
        "of OBJ/PLY meshes with one topology, or NumPy .npy/.npz arrays (F, N, 3) with "
        "--units and --frame-rate. A folder of capture files "
        f"({', '.join(FILE_SUFFIXES)}), or several captures, give one output set each in "
        "the folder -o.",
        epilog=OUTPUT_FORMAT + f"\n\nframe status: {statuses}. Frames that are too few points, "
        "degenerate or a scale mismatch get no pose (NaN).\n\nAn input of the run is never "
        "an output, even with --force. Times are kept from the capture (a CSV time or TRC Time "
        "column) and written in full precision; a declared frame rate that disagrees with a "
        "time column is warned about, and the time column wins.\n\nexit status: 0 done, 1 "
        "bad input, a capture failed, or no frame besides the reference got a pose (one-line "
        "reason on stderr), 2 bad command line, 130 interrupted (Ctrl-C), 128+N ended by "
        "signal N (SIGTERM, SIGHUP); no partial outputs are left in any case.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    stabilize.add_argument(
        "capture",
        metavar="CAPTURE",
        nargs="+",
        help="capture file, a folder of capture files, or a folder / glob pattern of mesh files",
    )
    stabilize.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        required=True,
        help="output path: writes OUT.npz, OUT_pose.csv, "
        "OUT_stabilised.c3d and OUT_stabilised.trc (a folder for "
        "several captures; OUT ending in / is a folder, created if needed)",
    )
    stabilize.add_argument(
        "--force", action="store_true", help="replace existing output files (never an input)"
    )
    stabilize.add_argument(
        "--formats",
        type=_formats,
        default=list(OUTPUT_SUFFIXES),
        metavar="F[,F...]",
        help=f"output files to write (default {','.join(OUTPUT_SUFFIXES)})",
    )
    stabilize.add_argument(
        "--on-bad-frame",
        choices=ON_BAD_FRAME,
        default="skip",
        help="skip: frames that cannot be fitted get a NaN pose and are "
        "counted (default); fail: stop at the first frame whose status "
        "is not ok or floor hit, writing nothing",
    )
    stabilize.add_argument(
        "--reference-frame",
        type=int,
        default=0,
        metavar="F",
        help="frame the head motion is measured against (default 0; negative counts from the end)",
    )
    stabilize.add_argument(
        "--power",
        type=float,
        default=2.0,
        metavar="P",
        help="exponent of the cos^P weight function (default 2, the paper's)",
    )
    stabilize.add_argument(
        "--min-rigid",
        type=_min_rigid,
        default=0.1,
        metavar="M",
        help="floor on the rigid set: a count (>= 3) or a fraction of the markers (default 0.1)",
    )
    stabilize.add_argument(
        "--predefined",
        type=_marker_list,
        metavar="MARKER[,MARKER...]",
        help="fit by least squares on these markers (at least 3, each once) instead of "
        "WCME, e.g. ForeHead_L,ForeHead_M,ForeHead_R,NoseTop,NoseHead",
    )
    stabilize.add_argument(
        "--sequence",
        action="store_true",
        help="choose the rigid markers from the whole sequence "
        "(wcme.estimate_sequence, beyond the paper) instead of frame by "
        "frame; it holds the whole capture in memory (about 270 bytes "
        "per marker per frame) and refuses captures of more than "
        f"{SEQUENCE_MAX_SAMPLES:,} markers x frames",
    )
    stabilize.add_argument(
        "--acceleration",
        choices=ACCELERATIONS,
        default=DEFAULT_ACCELERATION,
        help="none: the paper's plain weight loop (default); anderson: "
        "its fixed point reached by Anderson extrapolation (needs "
        "numba), about 1.8 times fewer fits on the synthetic test with "
        "the same rigid sets, but other rigid sets in 1-4 %% of the "
        "frames of real marker clips",
    )
    stabilize.add_argument(
        "--max-iterations",
        type=int,
        default=DEFAULT_MAX_ITERATIONS,
        metavar="N",
        help=f"cap on WCME iterations per frame (default {DEFAULT_MAX_ITERATIONS})",
    )
    stabilize.add_argument(
        "--tol",
        type=float,
        default=DEFAULT_TOL,
        metavar="T",
        help=f"stopping tolerance, relative to the size of the reference (default {DEFAULT_TOL:g})",
    )
    stabilize.add_argument(
        "--units",
        metavar="UNIT",
        help="length unit of the capture, overriding the file's: "
        + ", ".join(sorted(set(LENGTH_UNITS), key=lambda unit: (LENGTH_UNITS[unit], unit))),
    )
    stabilize.add_argument(
        "--frame-rate",
        type=float,
        metavar="HZ",
        help="frame rate for captures that do not declare one (meshes, CSV)",
    )
    stabilize.add_argument(
        "--chunk-frames",
        type=int,
        default=DEFAULT_CHUNK_FRAMES,
        metavar="N",
        help=f"frames read and estimated per step (default {DEFAULT_CHUNK_FRAMES}); bounds the memory",
    )
    batch = stabilize.add_mutually_exclusive_group()
    batch.add_argument(
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="with several captures, stabilise N at a time in local processes (default 1: one "
        "after the other); outputs, messages and the table are those of the serial run",
    )
    batch.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="with several captures, run each as a task on the Dask distributed scheduler at "
        "ADDRESS (e.g. tcp://10.0.0.5:8786; pip install wcme[cluster]); its workers must see "
        "the captures and -o at the same paths",
    )
    stabilize.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    stabilize.set_defaults(run=_run_stabilize)

    info = commands.add_parser(
        "info",
        help="describe a capture (frames, markers, frame rate)",
        description="Read a capture and print what it holds.",
    )
    info.add_argument("capture", metavar="CAPTURE")
    info.add_argument("--units", metavar="UNIT")
    info.add_argument("--frame-rate", type=float, metavar="HZ")
    info.set_defaults(run=_run_info)
    return parser


def _run_info(arguments) -> int:
    source = open_source(arguments.capture, units=arguments.units, frame_rate=arguments.frame_rate)
    missing = sum(
        int((~np.isfinite(points).all(axis=2)).sum())
        for _, points, _ in source.chunks(DEFAULT_CHUNK_FRAMES * 10)
    )
    print(
        f"{source.name}: {source.n_frames} frames x {len(source.marker_names)} markers at "
        f"{source.frame_rate:g} Hz ({source.n_frames / source.frame_rate:.2f} s), "
        f"{missing} missing samples"
    )
    print("markers: " + ", ".join(source.marker_names))
    return 0


def _check_options(arguments) -> None:
    """Reject bad options before any input is read (ValueError with a one-line reason)."""
    try:
        check_options(power=arguments.power, tol=arguments.tol, max_iterations=arguments.max_iterations)
    except ValueError as error:
        raise ValueError("--" + str(error).replace("_", "-", 1).replace("=", " ", 1)) from None
    resolve_count(arguments.min_rigid, np.array([100]), "--min-rigid")
    if arguments.units is not None:
        try:
            length_unit_scale(arguments.units)
        except ValueError as error:
            raise ValueError(f"--units: {error}") from None
    if arguments.chunk_frames < 1:
        raise ValueError(f"--chunk-frames {arguments.chunk_frames} must be at least 1")
    if arguments.jobs < 1:
        raise ValueError(f"--jobs {arguments.jobs} must be at least 1 (the number of processes)")


class BadFrameError(ValueError):
    """A frame's status stopped the run (``--on-bad-frame fail``)."""


@dataclass
class Outcome:
    name: str
    n_frames: int = 0
    summary: dict | None = None
    error: str | None = None
    written: list | None = None
    used: tuple | None = None  # (min, median, max) markers used per frame
    posed: int = 0  # frames other than the reference frame that got a pose


def stabilize_one(
    spec: str | Path,
    out: str | Path,
    arguments: argparse.Namespace,
    *,
    progress_position: int = 0,
    progress: bool = True,
) -> Outcome:
    """Stabilise one capture into the outputs for ``out``; exceptions are bad input.

    ``progress``: show a progress bar on stderr for long captures (unless ``--quiet``).
    """
    source = open_source(spec, units=arguments.units, frame_rate=arguments.frame_rate)
    outcome = Outcome(name=source.name, n_frames=source.n_frames)
    if source.n_frames == 0:
        raise ValueError(f"{source.name} holds no frames")
    check_min_rigid(arguments.min_rigid, len(source.marker_names))
    paths = output_paths(out, arguments.formats)
    # an input of any capture of the run is never an output (a folder may hold a's outputs)
    run_inputs = list(source.inputs) + list(getattr(arguments, "run_inputs", ()))
    check_outputs(paths.values(), run_inputs, force=arguments.force)
    indices = None
    if arguments.predefined is not None:
        lookup = {name: i for i, name in enumerate(source.marker_names)}
        unknown = [name for name in arguments.predefined if name not in lookup]
        if unknown:
            shown = ", ".join(source.marker_names[:12]) + (" ..." if len(lookup) > 12 else "")
            raise ValueError(f"marker(s) {', '.join(unknown)} not in {source.name}; it has {shown}")
        indices = np.array([lookup[name] for name in arguments.predefined])
    reference_frame = _check_reference_frame(
        arguments.reference_frame, source.frame, source.n_frames, "--reference-frame"
    )
    reference = drop_wild_reference_samples(source.frame(reference_frame), source.marker_names, source.name)
    options = dict(
        capture=source.name,
        reference_frame=arguments.reference_frame,
        power=arguments.power,
        min_rigid=arguments.min_rigid,
        predefined=arguments.predefined,
        max_iterations=arguments.max_iterations,
        tol=arguments.tol,
        units=arguments.units,
        frame_rate=source.frame_rate,
        on_bad_frame=arguments.on_bad_frame,
        sequence=arguments.sequence,
        acceleration=arguments.acceleration,
    )
    estimation_options = dict(
        power=arguments.power,
        min_rigid=arguments.min_rigid,
        max_iterations=arguments.max_iterations,
        tol=arguments.tol,
        acceleration=arguments.acceleration,
    )
    method = "predefined" if indices is not None else ("wcme_sequence" if arguments.sequence else "wcme")
    outputs = OutputSet(paths, source, reference_frame=reference_frame, method=method, options=options)
    bar = None
    if progress and not arguments.quiet and source.n_frames > arguments.chunk_frames:
        from tqdm import tqdm

        bar = tqdm(
            total=source.n_frames,
            unit="frame",
            file=sys.stderr,
            desc=source.name,
            leave=False,
            mininterval=0.5,
            position=progress_position,
        )
    used_counts = np.zeros(len(source.marker_names) + 1, int)
    try:
        if arguments.sequence:
            check_sequence_size(source.n_frames, len(source.marker_names), source.name)
            chunks = list(source.chunks(arguments.chunk_frames))
            whole = _estimate_chunk(
                reference,
                np.concatenate([points for _, points, _ in chunks]),
                predefined_indices=indices,
                sequence=True,
                **estimation_options,
            )
            steps = (
                (start, points, times, frame_range(whole, start, start + len(points)))
                for start, points, times in chunks
            )
        else:
            steps = (
                (
                    start,
                    points,
                    times,
                    _estimate_chunk(reference, points, predefined_indices=indices, **estimation_options),
                )
                for start, points, times in source.chunks(arguments.chunk_frames)
            )
        # A chunk's outputs are written on a thread while the next chunk is read and estimated
        # (the estimate's kernel and most of the writing release the GIL); one chunk at a time
        # is in writing, so the files are written in frame order and the memory stays bounded.
        with ThreadPoolExecutor(1, thread_name_prefix="wcme-writer") as writer:
            pending = None
            for start, points, times, result in steps:
                if arguments.on_bad_frame == "fail" and result.bad.any():
                    first = int(np.flatnonzero(result.bad)[0])
                    raise BadFrameError(
                        f"{source.name}: frame {start + first} is '{result.status[first]}' and "
                        "--on-bad-frame fail stops there; nothing was written (use --on-bad-frame "
                        "skip to give such frames a NaN pose)"
                    )
                if pending is not None:
                    with _naming_outputs(paths):
                        pending.result()
                pending = writer.submit(outputs.write, start, points, times, result)
                posed = ~result.failed
                if start <= reference_frame < start + len(points):
                    posed[reference_frame - start] = False
                outcome.posed += int(posed.sum())
                fitted = result.n_rigid[~result.failed]
                if fitted.size:
                    used_counts += np.bincount(fitted, minlength=used_counts.size)
                if bar is not None:
                    bar.update(len(points))
            if pending is not None:
                with _naming_outputs(paths):
                    pending.result()
        with _naming_outputs(paths):
            written = outputs.commit()
    except BaseException:
        outputs.abort()
        raise
    finally:
        if bar is not None:
            bar.close()
    outcome.summary = outputs.summary
    outcome.written = written
    if used_counts.sum():
        present = np.flatnonzero(used_counts)
        cumulative = np.cumsum(used_counts)
        median = int(np.searchsorted(cumulative, cumulative[-1] / 2))
        outcome.used = (int(present[0]), median, int(present[-1]))
    return outcome


@contextlib.contextmanager
def _naming_outputs(paths: dict):
    """Name the outputs in an OSError that names no file (``[Errno 28] No space left``...)."""
    try:
        yield
    except OSError as error:
        if error.filename is not None or error.errno is None:
            raise
        names = ", ".join(str(path) for path in paths.values())
        raise OSError(error.errno, f"{error.strerror or error} while writing {names}") from None


def check_posed(outcome: Outcome) -> None:
    """Refuse a capture in which no frame besides the reference frame got a pose."""
    if outcome.n_frames > 1 and outcome.posed == 0:
        counts = ", ".join(f"{name} {count}" for name, count in (outcome.summary or {}).items())
        raise ValueError(
            f"{outcome.name}: no frame besides the reference got a pose ({counts}); the outputs "
            f"were written ({', '.join(str(p) for p in outcome.written or [])}), but check "
            "--predefined, --min-rigid and the markers' visibility"
        )


def _describe(outcome: Outcome) -> str:
    summary = outcome.summary or {}
    counts = ", ".join(f"{name} {count}" for name, count in summary.items())
    used = ""
    if outcome.used:
        used = f"; markers used per frame {outcome.used[0]}-{outcome.used[2]} (median {outcome.used[1]})"
    floor = summary.get(_motion.STATUS_FLOOR_HIT, 0)
    return (
        f"{outcome.name}: {outcome.n_frames} frames ({counts}){used}, floor hits {floor}; "
        f"wrote {', '.join(str(p) for p in outcome.written)}"
    )


def _summary_table(outcomes) -> str:
    columns = ["capture", "frames"] + list(_motion.STATUSES) + ["result"]
    rows = []
    for outcome in outcomes:
        summary = outcome.summary or {}
        rows.append(
            [outcome.name, str(outcome.n_frames) if outcome.error is None else "-"]
            + [str(summary.get(name, 0)) if outcome.error is None else "-" for name in _motion.STATUSES]
            + ["done" if outcome.error is None else f"FAILED: {outcome.error}"]
        )
    widths = [max(len(columns[k]), *(len(row[k]) for row in rows)) for k in range(len(columns) - 1)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns[:-1], widths)) + "  " + columns[-1]]
    for row in rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(row[:-1], widths)) + "  " + row[-1])
    return "\n".join(lines)


def _run_stabilize(arguments) -> int:
    _check_options(arguments)
    captures = expand_inputs(arguments.capture)
    arguments.run_inputs = [file for spec in captures for file in input_files(spec)]
    several = len(captures) > 1
    if several:
        folder = Path(arguments.output)
        if folder.exists() and not folder.is_dir():
            raise ValueError(f"-o {folder} must be a folder when stabilising {len(captures)} captures")
        stems = [output_stem(c) for c in captures]
        repeated = sorted({s for s in stems if stems.count(s) > 1})
        if repeated:
            raise ValueError(
                f"captures {', '.join(repeated)} would share output names in "
                f"{folder}; stabilise them into different folders"
            )
        targets = [folder / stem for stem in stems]
    else:
        out = Path(arguments.output)
        if out.is_dir() or str(arguments.output).endswith(("/", os.sep)):  # -o FOLDER/ : into it
            out = out / output_stem(captures[0])
        targets = [out]
    if not several:
        outcome = stabilize_one(captures[0], targets[0], arguments)
        _report_bad_frames(outcome)
        check_posed(outcome)
        if not arguments.quiet:
            print(_describe(outcome), file=sys.stderr)
        return 0
    if arguments.scheduler:
        outcomes = _run_on_cluster(captures, targets, arguments)
    elif arguments.jobs > 1:
        outcomes = _run_in_processes(captures, targets, arguments)
    else:
        outcomes = (_stabilize_task(spec, target, arguments) for spec, target in zip(captures, targets))
    results = []
    for outcome, messages in outcomes:  # in the order of the captures, whatever ran them
        for message in messages:
            print(message, file=sys.stderr)
        results.append(outcome)
    print(_summary_table(results), file=sys.stderr)
    return 1 if any(outcome.error for outcome in results) else 0


def _stabilize_task(spec, target, arguments, *, progress=True) -> tuple[Outcome, list]:
    """One capture of a batch: its :class:`Outcome` and the lines it has for stderr.

    Never raises for a failed capture (any exception, bad input or not, is its outcome's
    ``error``), so one capture cannot stop the others; only an interrupt (Ctrl-C) stops
    the batch. A module-level function, so that worker processes and Dask can run it.
    """
    try:
        outcome = stabilize_one(spec, target, arguments, progress=progress)
    except Exception as error:
        if isinstance(error, (ValueError, OSError, ImportError)):  # bad input, said in one line
            reason = _one_line(error)
        else:  # a defect of the program met on this capture
            reason = f"{spec}: unexpected {type(error).__name__}: {_one_line(error)}"
        return Outcome(name=Path(spec).name, error=reason), [f"{PROGRAM} stabilize: error: {reason}"]
    return outcome, _bad_frame_messages(outcome)


def _run_in_processes(captures, targets, arguments):
    """Yield ``(outcome, messages)`` of each capture in order, from ``--jobs`` local processes."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # spawn: workers start clean (no copied threads or locks) and behave the same on every OS
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(min(arguments.jobs, len(captures)), mp_context=context) as pool:
        futures = [
            pool.submit(_stabilize_task, spec, target, arguments, progress=False)
            for spec, target in zip(captures, targets)
        ]
        try:
            for spec, future in zip(captures, futures):
                yield _task_result(spec, future.result)
        finally:
            for future in futures:
                future.cancel()


def _run_on_cluster(captures, targets, arguments):
    """Yield ``(outcome, messages)`` of each capture in order, run as one task each on the
    Dask distributed scheduler ``--scheduler``.

    The workers must import the same ``wcme`` and see the captures and the output folder at the
    same paths (a shared file system): each task gets absolute paths, since a worker does not
    share this process's working directory, and its messages name the paths as given here.
    """
    try:
        import distributed
    except ImportError:
        raise ImportError(
            "--scheduler needs Dask distributed: pip install 'dask[distributed]' (or pip install "
            "wcme[cluster])"
        ) from None
    try:
        client = distributed.Client(arguments.scheduler, timeout=CLUSTER_CONNECT_SECONDS)
    except (OSError, TimeoutError) as error:
        raise OSError(
            f"--scheduler {arguments.scheduler}: no Dask scheduler answered ({_one_line(error)}); "
            "check the address (e.g. tcp://host:8786) and that the scheduler is running"
        ) from None
    run = uuid.uuid4().hex  # task names unique to this run, on a scheduler that may serve others
    with client:
        futures = [
            client.submit(
                _cluster_task,
                spec,
                target,
                arguments,
                key=f"wcme-stabilize-{index}-{Path(spec).name}-{run}",
                pure=False,
            )
            for index, (spec, target) in enumerate(zip(captures, targets))
        ]
        try:
            for spec, future in zip(captures, futures):
                yield _task_result(spec, future.result)
        finally:
            client.cancel(futures)


def _cluster_task(spec, target, arguments) -> tuple[Outcome, list]:
    """:func:`_stabilize_task` with absolute paths, reporting the paths as they were given."""
    paths = {str(Path(spec).absolute()): str(spec), str(Path(target).absolute()): str(target)}
    outcome, messages = _stabilize_task(*paths, arguments, progress=False)
    for absolute, given in paths.items():
        messages = [line.replace(absolute, given) for line in messages]
        if outcome.error:
            outcome.error = outcome.error.replace(absolute, given)
        if outcome.written:
            outcome.written = [Path(str(path).replace(absolute, given)) for path in outcome.written]
    return outcome, messages


def _task_result(spec, result) -> tuple[Outcome, list]:
    """``result()`` of a capture's task; a task that died (its worker process killed, say)
    is that capture's failure, not the batch's."""
    try:
        return result()
    except Exception as error:
        reason = f"{spec}: its worker stopped ({type(error).__name__}: {_one_line(error)})"
        return Outcome(name=Path(spec).name, error=reason), [f"{PROGRAM} stabilize: error: {reason}"]


def _report_bad_frames(outcome: Outcome) -> None:
    for message in _bad_frame_messages(outcome):
        print(message, file=sys.stderr)


def _bad_frame_messages(outcome: Outcome) -> list:
    summary = outcome.summary or {}
    bad = {name: count for name, count in summary.items() if name in _motion.BAD_STATUSES}
    if not bad:
        return []
    return [
        f"{PROGRAM} stabilize: warning: {outcome.name}: "
        + ", ".join(f"{count} of {outcome.n_frames} frames {name}" for name, count in bad.items())
        + " (see the status column; frames without a pose have NaN)"
    ]


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: unwinds like Ctrl-C, so temporary outputs are removed."""

    def __init__(self, signal_number: int):
        super().__init__(signal_number)
        self.signal_number = signal_number


#: Signals that end a run cleanly (temporary files removed, one line on stderr, exit 128 + N).
TERMINATING_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


def _terminate(signal_number, frame):
    raise Terminated(signal_number)


@contextlib.contextmanager
def _clean_exits(command: str):
    """While running a command: SIGTERM/SIGHUP raise :class:`Terminated`, warnings print as one
    line ``wcme COMMAND: warning: ...``; both restored afterwards."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for number in TERMINATING_SIGNALS:
            previous[number] = signal.signal(number, _terminate)
    format_warning = warnings.formatwarning
    warnings.formatwarning = lambda message, *args, **kwargs: f"{PROGRAM} {command}: warning: {message}\n"
    try:
        yield
    finally:
        warnings.formatwarning = format_warning
        for number, handler in previous.items():
            signal.signal(number, handler)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 done, 1 bad input, 2 bad usage,
    130 interrupted by Ctrl-C, 128 + N ended by signal N: SIGTERM, SIGHUP)."""
    parser = build_parser()
    try:
        arguments = parser.parse_args(argv)
    except SystemExit as exit_:  # --help, --version and usage errors
        return int(exit_.code or 0)
    try:
        with _clean_exits(arguments.command):
            return arguments.run(arguments)
    except KeyboardInterrupt:
        print(f"{PROGRAM} {arguments.command}: interrupted; no partial outputs left", file=sys.stderr)
        return 130
    except Terminated as stop:
        name = signal.Signals(stop.signal_number).name
        print(f"{PROGRAM} {arguments.command}: ended by {name}; no partial outputs left", file=sys.stderr)
        return 128 + stop.signal_number
    except BrokenPipeError:  # e.g. `wcme info ... | head -1`: the reader left, not an error
        with contextlib.suppress(OSError, ValueError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return 0
    except (ValueError, OSError, ImportError) as error:
        print(f"{PROGRAM} {arguments.command}: error: {_one_line(error)}", file=sys.stderr)
        return 1
