"""The ``wcme`` command: stabilise a capture of your own with WCME.

    python -m wcme stabilize CAPTURE -o OUT [options]
    python -m wcme info CAPTURE

``stabilize`` reads any capture :func:`wcme.read_capture` supports, estimates
the rigid head motion of every frame onto a reference frame with
:func:`wcme.estimate` (or a least-squares fit on a predefined marker set),
and writes the result (format in :data:`OUTPUT_FORMAT`). Bad input ends the
command with exit status 1 and a one-line reason on stderr.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import warnings
from dataclasses import fields
from pathlib import Path

import numpy as np

from . import __version__
from .baselines import fit_points
from .capture import Capture, read_capture
from .estimator import ConvergenceWarning, estimate
from .motion import MotionEstimate, resolve_count

PROGRAM = "wcme"

#: Frames estimated per step; progress is reported after each step.
DEFAULT_CHUNK_FRAMES = 500

#: Iteration cap of the command (the library's default, 100, leaves up to 10 %
#: of the AnimFace frames unsettled at tol = 1e-9 m; all settle within 988).
DEFAULT_MAX_ITERATIONS = 2000

OUTPUT_FORMAT = """\
output files:
  OUT.npz (numpy archive; numpy.load(path) gives these named arrays)
    marker_names       (N,) str      marker names, in the order of every N axis
    frame_rate         ()  float     Hz
    time               (F,) float    seconds
    reference_frame    ()  int       frame the head motion is measured against
    pose_rotation      (F, 3, 3)     head pose: points[f] ~ reference @ R[f].T + t[f]
    pose_translation   (F, 3)        metres
    stabilised_points  (F, N, 3)     metres, the points with the head motion removed
                                     (mapped into the reference frame's pose); NaN = missing
    rigid_mask         (F, N) bool   markers used (classed rigid) in each frame's fit
    weights            (F, N)        final weight of each marker in the fit
    residuals          (F, N)        metres, distance to the reference after stabilising
    floor_hit          (F,) bool     WCME stopped at its floor on the rigid set
    converged          (F,) bool     the weights settled before --max-iterations
    method             ()  str       "wcme" or "predefined"
    options            ()  str       JSON of the options used and the input file name
  OUT_pose.csv (one row per frame)
    frame, time [s], rot x/y/z [deg] (extrinsic x-y-z Euler angles of the head pose),
    tran x/y/z [m], points used, floor hit, converged
  (OUT may end in .npz; the CSV is written beside it.)"""


def stabilise(capture: Capture, *, reference_frame: int = 0, power: float = 2.0,
              min_rigid: int | float = 0.1, predefined=None,
              max_iterations: int = DEFAULT_MAX_ITERATIONS,
              chunk_frames: int = DEFAULT_CHUNK_FRAMES, progress=None) -> MotionEstimate:
    """Estimate the head motion of every frame of a capture onto one of its frames.

    Frames are estimated independently, so processing them in chunks gives
    the same result as one call; ``progress(n)`` is called after each chunk
    with the number of frames it held.

    Parameters
    ----------
    capture : Capture
    reference_frame : int
        Index of the frame the motion is measured against (the paper: 0).
    power, min_rigid, max_iterations : see :func:`wcme.estimate`
    predefined : list of str, optional
        Fit by least squares on these markers instead of WCME.
    chunk_frames : int
        Frames per estimation call.
    progress : callable, optional

    Returns
    -------
    MotionEstimate covering every frame (``reference ≈ points[f] @ R.T + t``).
    """
    n_frames = capture.n_frames
    if not -n_frames <= int(reference_frame) < n_frames:
        raise ValueError(f"reference frame {reference_frame} is outside the capture's "
                         f"{n_frames} frames (0..{n_frames - 1})")
    if int(chunk_frames) < 1:
        raise ValueError(f"chunk_frames={chunk_frames} must be at least 1")
    reference = capture.points[int(reference_frame)]
    indices = None if predefined is None else capture.marker_indices(list(predefined))
    chunks = []
    for start in range(0, n_frames, int(chunk_frames)):
        frames = capture.points[start:start + int(chunk_frames)]
        try:
            if indices is None:
                result = estimate(reference, frames, power=power, min_rigid=min_rigid,
                                  max_iterations=max_iterations)
            else:
                result = fit_points(reference, frames, indices)
        except ValueError as error:  # renumber the chunk's frame to the capture's
            message = re.sub(r"^frame (\d+)", lambda m: f"frame {int(m.group(1)) + start}",
                             str(error))
            raise ValueError(message) from None
        chunks.append(result)
        if progress is not None:
            progress(frames.shape[0])
    return concatenate(chunks)


def concatenate(results) -> MotionEstimate:
    """Join estimates of consecutive frame ranges into one (the first one's method and options)."""
    results = list(results)
    if len(results) == 1:
        return results[0]
    joined = {}
    for item in fields(MotionEstimate):
        values = [getattr(result, item.name) for result in results]
        joined[item.name] = np.concatenate(values) if isinstance(values[0], np.ndarray) else values[0]
    return MotionEstimate(**joined)


def output_paths(out) -> tuple[Path, Path]:
    """The archive and pose-table paths for ``-o OUT``: ``OUT.npz`` and ``OUT_pose.csv``."""
    out = Path(out)
    archive = out if out.suffix == ".npz" else out.with_name(out.name + ".npz")
    return archive, archive.with_name(archive.stem + "_pose.csv")


def write_stabilised(out, capture: Capture, result: MotionEstimate, *, reference_frame: int,
                     options: dict) -> tuple[Path, Path]:
    """Write the result of :func:`stabilise` in the format of :data:`OUTPUT_FORMAT`."""
    archive, table_path = output_paths(out)
    archive.parent.mkdir(parents=True, exist_ok=True)
    rotation, translation = result.pose()
    np.savez_compressed(
        archive,
        marker_names=np.array(capture.marker_names, dtype=str),
        frame_rate=np.float64(capture.frame_rate),
        time=capture.times,
        reference_frame=np.int64(reference_frame % capture.n_frames),
        pose_rotation=rotation,
        pose_translation=translation,
        stabilised_points=result.compensate(capture.points),
        rigid_mask=result.rigid,
        weights=result.weights,
        residuals=result.residuals,
        floor_hit=result.floor_hit,
        converged=result.converged,
        method=np.array("wcme" if result.method == "wcme" else "predefined"),
        options=np.array(json.dumps(options, sort_keys=True)),
    )
    table = result.pose_table()
    table.insert(0, "time [s]", capture.times)
    table["floor hit"] = result.floor_hit
    table["converged"] = result.converged
    table.to_csv(table_path, float_format="%.9g")
    return archive, table_path


def _min_rigid(text: str):
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is neither a count (e.g. 5) nor a fraction (e.g. 0.1)") from None


def _marker_list(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise argparse.ArgumentTypeError("give at least one marker name, comma separated")
    return names


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROGRAM,
        description="Weight Compensated Motion Estimation (WCME) for facial captures.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    stabilize = commands.add_parser(
        "stabilize", aliases=["stabilise"],
        help="remove the rigid head motion from a capture",
        description="Read a capture, estimate the head pose of every frame with WCME (or a "
                    "predefined marker set), and write the pose, the stabilised points and the "
                    "rigid mask. Captures: Maya ASCII (.ma, animCurveTL marker curves), C3D, "
                    "TRC, CSV (columns <marker>_x,_y,_z; optional time in s; '# units: mm' and "
                    "'# frame_rate: 60' lines), or a folder / glob of OBJ/PLY meshes with one "
                    "topology.",
        epilog=OUTPUT_FORMAT + "\n\nexit status: 0 done, 1 bad input (one-line reason on "
               "stderr), 2 bad command line.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    stabilize.add_argument("capture", metavar="CAPTURE",
                           help="capture file, or a folder / glob pattern of mesh files")
    stabilize.add_argument("-o", "--output", metavar="OUT", required=True,
                           help="output path: writes OUT.npz and OUT_pose.csv")
    stabilize.add_argument("--reference-frame", type=int, default=0, metavar="F",
                           help="frame the head motion is measured against (default 0; "
                                "negative counts from the end)")
    stabilize.add_argument("--power", type=float, default=2.0, metavar="P",
                           help="exponent of the cos^P weight function (default 2, the paper's)")
    stabilize.add_argument("--min-rigid", type=_min_rigid, default=0.1, metavar="M",
                           help="floor on the rigid set: a count (>= 3) or a fraction of the "
                                "markers (default 0.1)")
    stabilize.add_argument("--predefined", type=_marker_list, metavar="MARKER[,MARKER...]",
                           help="fit by least squares on these markers instead of WCME, e.g. "
                                "ForeHead_L,ForeHead_M,ForeHead_R,NoseTop,NoseHead")
    stabilize.add_argument("--max-iterations", type=int, default=DEFAULT_MAX_ITERATIONS,
                           metavar="N", help="cap on WCME iterations per frame (default "
                                             f"{DEFAULT_MAX_ITERATIONS})")
    stabilize.add_argument("--units", metavar="UNIT",
                           help="length unit of the capture, overriding the file's (mm, cm, m...)")
    stabilize.add_argument("--frame-rate", type=float, metavar="HZ",
                           help="frame rate for captures that do not declare one (meshes, CSV)")
    stabilize.add_argument("--chunk-frames", type=int, default=DEFAULT_CHUNK_FRAMES, metavar="N",
                           help=f"frames per step of the progress bar (default "
                                f"{DEFAULT_CHUNK_FRAMES})")
    stabilize.add_argument("-q", "--quiet", action="store_true",
                           help="no progress bar or summary")
    stabilize.set_defaults(run=_run_stabilize)

    info = commands.add_parser("info", help="describe a capture (frames, markers, frame rate)",
                               description="Read a capture and print what it holds.")
    info.add_argument("capture", metavar="CAPTURE")
    info.add_argument("--units", metavar="UNIT")
    info.add_argument("--frame-rate", type=float, metavar="HZ")
    info.set_defaults(run=_run_info)
    return parser


def _read(arguments) -> Capture:
    return read_capture(arguments.capture, units=arguments.units, frame_rate=arguments.frame_rate)


def _run_info(arguments) -> int:
    capture = _read(arguments)
    missing = capture.missing
    print(f"{capture.source}: {capture.n_frames} frames x {capture.n_markers} markers at "
          f"{capture.frame_rate:g} Hz ({capture.n_frames / capture.frame_rate:.2f} s), "
          f"{int(missing.sum())} missing samples")
    print("markers: " + ", ".join(capture.marker_names))
    return 0


def _check_options(arguments, capture: Capture) -> None:
    """Reject bad options before any work starts (ValueError with a one-line reason)."""
    if not -capture.n_frames <= arguments.reference_frame < capture.n_frames:
        raise ValueError(f"--reference-frame {arguments.reference_frame} is outside the "
                         f"capture's {capture.n_frames} frames (0..{capture.n_frames - 1})")
    if not (np.isfinite(arguments.power) and arguments.power > 0):
        raise ValueError(f"--power {arguments.power} must be a positive number (the paper: 2)")
    resolve_count(arguments.min_rigid, np.array([capture.n_markers]), "--min-rigid")
    if arguments.max_iterations < 1:
        raise ValueError(f"--max-iterations {arguments.max_iterations} must be at least 1")
    if arguments.chunk_frames < 1:
        raise ValueError(f"--chunk-frames {arguments.chunk_frames} must be at least 1")
    if arguments.predefined is not None:
        capture.marker_indices(arguments.predefined)


def _run_stabilize(arguments) -> int:
    capture = _read(arguments)
    _check_options(arguments, capture)
    show = not arguments.quiet and capture.n_frames > arguments.chunk_frames
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(total=capture.n_frames, unit="frame", file=sys.stderr, desc="stabilize",
                   leave=False)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            result = stabilise(
                capture, reference_frame=arguments.reference_frame, power=arguments.power,
                min_rigid=arguments.min_rigid, predefined=arguments.predefined,
                max_iterations=arguments.max_iterations, chunk_frames=arguments.chunk_frames,
                progress=bar.update if bar is not None else None,
            )
    finally:
        if bar is not None:
            bar.close()
    options = dict(
        capture=capture.source, reference_frame=arguments.reference_frame,
        power=arguments.power, min_rigid=arguments.min_rigid, predefined=arguments.predefined,
        max_iterations=arguments.max_iterations, units=arguments.units,
        frame_rate=capture.frame_rate,
    )
    archive, table = write_stabilised(arguments.output, capture, result,
                                      reference_frame=arguments.reference_frame, options=options)
    unsettled = int((~result.converged).sum())
    if unsettled:
        print(f"{PROGRAM} stabilize: warning: {unsettled} of {capture.n_frames} frames reached "
              f"--max-iterations={arguments.max_iterations} before their weights settled",
              file=sys.stderr)
    if not arguments.quiet:
        used = result.n_rigid
        print(f"{capture.source}: {capture.n_frames} frames, {capture.n_markers} markers; "
              f"markers used per frame {int(used.min())}-{int(used.max())} "
              f"(median {float(np.median(used)):g}), floor hits {int(result.floor_hit.sum())}; "
              f"wrote {archive} and {table}", file=sys.stderr)
    return 0


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 done, 1 bad input, 2 bad usage)."""
    parser = build_parser()
    try:
        arguments = parser.parse_args(argv)
    except SystemExit as exit_:  # --help, --version and usage errors
        return int(exit_.code or 0)
    try:
        return arguments.run(arguments)
    except (ValueError, OSError, ImportError) as error:
        print(f"{PROGRAM} {arguments.command}: error: {_one_line(error)}", file=sys.stderr)
        return 1
