"""The ``wcme`` command: stabilize captures of your own with WCME.

    python -m wcme stabilize CAPTURE [CAPTURE ...] -o OUT [options]
    python -m wcme info CAPTURE

``stabilize`` reads any capture :func:`wcme.read_capture` supports (C3D files
a chunk of frames at a time, so an hour of capture needs the memory of one
chunk), estimates the rigid head motion of every frame onto a reference frame
with :func:`wcme.estimate` (or a least-squares fit on a predefined marker
set), and writes the result (format in
:data:`wcme.stabilization.OUTPUT_FORMAT`). Every frame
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

Times are written in full precision, and the stabilized C3D and TRC keep the
capture's timeline (:func:`wcme.stabilization.frame_timeline`): frame numbers from
``round(time * rate) + 1``, frames absent from the timeline written to the
C3D as frames of invalid samples. A wild sample in the reference frame is
left out of the reference (:func:`wcme.stabilization.drop_wild_reference_samples`). Warnings
print as one line ``wcme stabilize: warning: ...``.

Bad input ends the command with exit status 1 and a one-line reason on
stderr; so does a capture in which no frame besides the reference got a
pose (its outputs are written). ``docs/stabilize.md`` lists how odd and
damaged files are treated.

This module is the command line only (arguments, messages, exit codes, the
batch of captures run in processes or on a Dask cluster); stabilizing a
capture and writing the result is :mod:`wcme.stabilization`, which Python code
calls directly.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import sys
import threading
import uuid
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from . import motion as _motion
from .capture import (
    FILE_SUFFIXES,
    LENGTH_UNITS,
    READERS,
    length_unit_scale,
)
from .estimator import check_min_rigid
from .motion import resolve_count
from .options import (
    ACCELERATIONS,
    DEFAULT_ACCELERATION,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_MIN_RIGID,
    DEFAULT_POWER,
    DEFAULT_TOL,
    check_options,
)
from .stabilization import (
    DEFAULT_CHUNK_FRAMES,
    OUTPUT_FORMAT,
    OUTPUT_SUFFIXES,
    SEQUENCE_MAX_SAMPLES,
    OutputSet,
    check_outputs,
    check_reference_frame,
    check_sequence_size,
    drop_wild_reference_samples,
    estimate_chunk,
    frame_range,
    input_files,
    open_source,
    output_paths,
)

PROGRAM = "wcme"

#: Seconds ``--scheduler`` waits for the Dask scheduler to answer before giving up.
CLUSTER_CONNECT_SECONDS = 30

#: ``--on-bad-frame`` choices.
ON_BAD_FRAME = ("skip", "fail")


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
    # both commands read captures alike
    units_help = "length unit of the capture, overriding the file's: " + ", ".join(
        sorted(set(LENGTH_UNITS), key=lambda unit: (LENGTH_UNITS[unit], unit))
    )
    rate_help = "frame rate for captures that do not declare one (meshes, CSV)"
    stabilize = commands.add_parser(
        "stabilize",
        help="remove the rigid head motion from captures",
        description="Read captures, estimate the head pose of every frame with WCME (or a "
        "predefined marker set), and write the pose, the stabilized points and the "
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
        "OUT_stabilized.c3d and OUT_stabilized.trc (a folder for "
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
        default=DEFAULT_POWER,
        metavar="P",
        help=f"exponent of the cos^P weight function (default {DEFAULT_POWER:g}, the paper's)",
    )
    stabilize.add_argument(
        "--min-rigid",
        type=_min_rigid,
        default=DEFAULT_MIN_RIGID,
        metavar="M",
        help="floor on the rigid set: a count (>= 3) or a fraction of the markers "
        f"(default {DEFAULT_MIN_RIGID:g})",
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
    stabilize.add_argument("--units", metavar="UNIT", help=units_help)
    stabilize.add_argument("--frame-rate", type=float, metavar="HZ", help=rate_help)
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
        help="with several captures, stabilize N at a time in local processes (default 1: one "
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
    info.add_argument(
        "capture", metavar="CAPTURE", help="capture file, or a folder / glob pattern of mesh files"
    )
    info.add_argument("--units", metavar="UNIT", help=units_help)
    info.add_argument("--frame-rate", type=float, metavar="HZ", help=rate_help)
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
    """Stabilize one capture into the outputs for ``out``; exceptions are bad input.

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
    reference_frame = check_reference_frame(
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
    weight_options = check_options(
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
            whole = estimate_chunk(
                reference,
                np.concatenate([points for _, points, _ in chunks]),
                predefined_indices=indices,
                options=weight_options,
                sequence=True,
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
                    estimate_chunk(reference, points, predefined_indices=indices, options=weight_options),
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
            raise ValueError(f"-o {folder} must be a folder when stabilizing {len(captures)} captures")
        stems = [output_stem(c) for c in captures]
        repeated = sorted({s for s in stems if stems.count(s) > 1})
        if repeated:
            raise ValueError(
                f"captures {', '.join(repeated)} would share output names in "
                f"{folder}; stabilize them into different folders"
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
