#!/usr/bin/env python3
"""Can ``wcme stabilize`` handle an hour of capture? Frames/s streamed against in memory, and peak memory.

Run from the repository root (about 15 minutes here for the default sizes):

    .venv/bin/python benchmarks/streaming.py             # writes benchmarks/streaming_results.{json,md}
    .venv/bin/python benchmarks/streaming.py --quick     # 7,200 and 72,000 frames, writes nothing

What it does, in one run:

1. writes a synthetic capture of 41 markers (a face-sized marker layout
   moving rigidly, 10 markers also deforming, 0.05 mm noise, a few occluded
   samples) at 200 fps as a C3D file in a temporary folder (never in the
   repository), a chunk of frames at a time, for each size (default 72,000
   frames = 6 minutes and 720,000 frames = 1 hour);
2. runs, ``--repeat`` times each and alternating so both see the same load:
   the streamed command ``python -m wcme stabilize FILE -o OUT`` as a child
   process with every output format (npz, pose CSV, stabilized C3D and TRC)
   and the default chunk, measuring its wall time, CPU time and peak resident
   memory (``os.wait4``); and, in another child, ``wcme.estimate`` on the same
   frames held in memory (read first, not timed), with the command's options;
3. reports frames/s of both, their ratio (the goal: streamed at least
   :data:`GOAL_RATIO` of in memory), peak memory (goal: under
   :data:`GOAL_PEAK_MB` MB), and the load average before each run.

The machine may be shared: the ratio of two runs made back to back is what
counts, and the medians over the repeats are reported beside the best runs.
Benchmarks are not tests: the unit tests check that streamed and in-memory
runs agree (tests/test_stabilize_defects.py).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed import machine  # noqa: E402

from wcme import capture as cap  # noqa: E402

HERE = Path(__file__).resolve().parent
FRAME_RATE = 200.0
N_MARKERS = 41
SIZES = (72_000, 720_000)
QUICK_SIZES = (7_200, 72_000)
WRITE_CHUNK = 20_000


def synthetic_chunk(rng, start, n_frames, layout):
    """Frames ``start ... start + n_frames`` of the synthetic session, (k, 41, 3) metres."""
    t = (start + np.arange(n_frames)) / FRAME_RATE
    angles = np.radians(
        np.stack(
            [
                8 * np.sin(2 * np.pi * t / 7.0),
                12 * np.sin(2 * np.pi * t / 11.0 + 1.0),
                5 * np.sin(2 * np.pi * t / 5.0 + 2.0),
            ],
            axis=1,
        )
    )
    from scipy.spatial.transform import Rotation

    rotation = Rotation.from_euler("xyz", angles).as_matrix()
    translation = 0.02 * np.stack([np.sin(t / 3.0), np.cos(t / 4.0), np.sin(t / 5.0)], axis=1)
    shape = np.broadcast_to(layout, (n_frames,) + layout.shape).copy()
    shape[:, :10, 1] -= 0.01 * (1 + np.sin(2 * np.pi * t / 1.5))[:, None]  # a jaw opening
    frames = np.einsum("fij,fnj->fni", rotation, shape) + translation[:, None]
    frames += rng.normal(scale=5e-5, size=frames.shape)
    occluded = rng.random(frames.shape[:2]) < 0.002
    frames[occluded] = np.nan
    return frames


def write_session(path: Path, n_frames: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    layout = rng.uniform(-0.08, 0.08, (N_MARKERS, 3))
    names = [f"marker{i:02d}" for i in range(N_MARKERS)]
    with path.open("wb") as handle:
        writer = cap.C3DWriter(handle, names, FRAME_RATE, n_frames, units="mm")
        for start in range(0, n_frames, WRITE_CHUNK):
            writer.write(synthetic_chunk(rng, start, min(WRITE_CHUNK, n_frames - start), layout))
        writer.close()


#: The goals: streamed throughput at least this fraction of the in-memory one, peak memory of the
#: streamed run under this many MB, and an hour of capture (720,000 frames) in under this many s.
GOAL_RATIO = 0.5
GOAL_PEAK_MB = 1000
GOAL_HOUR_SECONDS = 30


def _child(command: list) -> tuple:
    """Run a child process; its wall time, CPU time (user + system), peak RSS (MB), exit status,
    stdout and stderr."""
    load = [round(x, 2) for x in os.getloadavg()]
    # files, not pipes: a long run's progress bar would fill a pipe that nobody reads until it ends
    with tempfile.TemporaryFile() as out_file, tempfile.TemporaryFile() as err_file:
        begin = time.perf_counter()
        child = subprocess.Popen(command, stdout=out_file, stderr=err_file)
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.perf_counter() - begin
        child.returncode = os.waitstatus_to_exitcode(status)
        out_file.seek(0)
        err_file.seek(0)
        out = out_file.read().decode(errors="replace")
        err = err_file.read().decode(errors="replace")
    measured = dict(
        seconds=round(wall, 2),
        cpu_seconds=round(usage.ru_utime + usage.ru_stime, 2),
        peak_rss_mb=round(usage.ru_maxrss / 1024, 1),
        exit_status=child.returncode,
        load_average_before=load,
    )
    return measured, out, err


def run_stabilize(source: Path, out: Path) -> dict:
    """Run the command as a child; its wall time, CPU time, peak RSS and exit status."""
    command = [sys.executable, "-m", "wcme", "stabilize", str(source), "-o", str(out), "--force"]
    measured, _, stderr = _child(command)
    # the command's summary line, without the output paths (temporary folders)
    summary = [line.split("; wrote ")[0] for line in stderr.splitlines() if line.startswith(source.name)]
    measured["summary"] = summary[-1] if summary else stderr[-400:]
    return measured


def run_in_memory(source: Path) -> dict:
    """``wcme.estimate`` on every frame of ``source`` held in memory, in a child process."""
    command = [sys.executable, str(Path(__file__).resolve()), "--in-memory", str(source)]
    measured, stdout, stderr = _child(command)
    if measured["exit_status"] != 0:
        raise RuntimeError(f"the in-memory run failed: {stderr[-400:]}")
    measured.update(json.loads(stdout.strip().splitlines()[-1]))
    return measured


def estimate_in_memory(source: Path) -> dict:
    """Read the capture whole, then time ``wcme.estimate`` with the command's default options
    (reference frame 0); prints the estimate's wall and CPU seconds as JSON."""
    import warnings

    import wcme
    from wcme import cli

    begin = time.perf_counter()
    capture = wcme.read_capture(source)
    read = time.perf_counter() - begin
    options = dict(min_rigid=0.1, acceleration=cli.DEFAULT_ACCELERATION)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        begin, cpu = time.perf_counter(), time.process_time()
        result = wcme.estimate(capture.points[0], capture.points, **options)
        wall, cpu = time.perf_counter() - begin, time.process_time() - cpu
    return dict(
        estimate_seconds=round(wall, 2),
        estimate_cpu_seconds=round(cpu, 2),
        read_seconds=round(read, 2),
        frames_estimated=int(result.rotation.shape[0]),
    )


def _label(name: str, n_frames: int) -> str:
    """``out_72000_pose.csv`` -> ``pose.csv``."""
    return name[len(f"out_{n_frames}") :].lstrip("_.")


def _median(values):
    return float(np.median(values))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes, writes nothing")
    parser.add_argument("--sizes", type=int, nargs="+", help="frame counts to run")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each kind per size (default 3)")
    parser.add_argument("--in-memory", metavar="C3D", help=argparse.SUPPRESS)  # the in-memory child
    arguments = parser.parse_args(argv)
    if arguments.in_memory:
        print(json.dumps(estimate_in_memory(Path(arguments.in_memory))))
        return 0
    sizes = arguments.sizes or (QUICK_SIZES if arguments.quick else SIZES)
    info = machine()
    rows = []
    with tempfile.TemporaryDirectory(prefix="wcme-streaming-") as folder:
        folder = Path(folder)
        for n_frames in sizes:
            source = folder / f"session_{n_frames}.c3d"
            begin = time.perf_counter()
            write_session(source, n_frames)
            written = time.perf_counter() - begin
            streamed, in_memory = [], []
            for _ in range(arguments.repeat):
                in_memory.append(run_in_memory(source))
                streamed.append(run_stabilize(source, folder / f"out_{n_frames}"))
                for run in streamed[-1:]:
                    run["frames_per_second"] = round(n_frames / run["seconds"])
                in_memory[-1]["frames_per_second"] = round(n_frames / in_memory[-1]["estimate_seconds"])
                print(
                    json.dumps(dict(frames=n_frames, in_memory=in_memory[-1], streamed=streamed[-1])),
                    flush=True,
                )
            outputs = {
                p.name: round(p.stat().st_size / 1e6, 1) for p in sorted(folder.glob(f"out_{n_frames}*"))
            }
            pairs = [s["frames_per_second"] / m["frames_per_second"] for s, m in zip(streamed, in_memory)]
            row = dict(
                frames=n_frames,
                minutes=round(n_frames / FRAME_RATE / 60, 1),
                markers=N_MARKERS,
                input_mb=round(source.stat().st_size / 1e6, 1),
                seconds_to_write_input=round(written, 1),
                streamed_frames_per_second_median=round(_median([r["frames_per_second"] for r in streamed])),
                streamed_frames_per_second_best=max(r["frames_per_second"] for r in streamed),
                streamed_seconds_median=round(_median([r["seconds"] for r in streamed]), 1),
                in_memory_frames_per_second_median=round(
                    _median([r["frames_per_second"] for r in in_memory])
                ),
                in_memory_frames_per_second_best=max(r["frames_per_second"] for r in in_memory),
                ratio_median=round(_median(pairs), 3),
                ratio_of_best=round(
                    max(r["frames_per_second"] for r in streamed)
                    / max(r["frames_per_second"] for r in in_memory),
                    3,
                ),
                ratio_cpu_median=round(
                    _median(
                        [m["estimate_cpu_seconds"] / s["cpu_seconds"] for s, m in zip(streamed, in_memory)]
                    ),
                    3,
                ),
                peak_rss_mb=max(r["peak_rss_mb"] for r in streamed),
                exit_status=max(r["exit_status"] for r in streamed),
                summary=streamed[-1]["summary"],
                load_averages=[r["load_average_before"][0] for r in in_memory + streamed],
                output_mb=outputs,
                streamed_runs=streamed,
                in_memory_runs=in_memory,
            )
            rows.append(row)
            for path in folder.iterdir():
                path.unlink()
    report = dict(machine=info, frame_rate=FRAME_RATE, repeat=arguments.repeat, rows=rows)
    verdicts = _verdicts(rows)
    report["goals"] = verdicts
    print(json.dumps(verdicts, indent=1))
    if arguments.quick:
        return 0
    (HERE / "streaming_results.json").write_text(json.dumps(report, indent=1) + "\n")
    (HERE / "streaming_results.md").write_text(_markdown(info, rows, verdicts, arguments.repeat))
    return 0


def _verdicts(rows) -> dict:
    """The goals, decided on the largest size run (medians over the repeats)."""
    row = rows[-1]
    return dict(
        frames=row["frames"],
        ratio_goal=GOAL_RATIO,
        ratio_median=row["ratio_median"],
        ratio_met=row["ratio_median"] >= GOAL_RATIO,
        peak_goal_mb=GOAL_PEAK_MB,
        peak_rss_mb=row["peak_rss_mb"],
        peak_met=row["peak_rss_mb"] < GOAL_PEAK_MB,
        hour_goal_seconds=GOAL_HOUR_SECONDS,
        hour_seconds_median=round(720_000 / row["streamed_frames_per_second_median"], 1),
        hour_met=720_000 / row["streamed_frames_per_second_median"] < GOAL_HOUR_SECONDS,
    )


def _markdown(info, rows, verdicts, repeat) -> str:
    said = {True: "met", False: "NOT met"}
    lines = [
        "# Streaming benchmark: `wcme stabilize` on long C3D captures, against `wcme.estimate` in memory",
        "",
        f"Written by `python benchmarks/streaming.py` on {info['date']}: {info['cpu']}, "
        f"{info['cores']} cores, {info['memory_gb']} GB, {info['system']}, Python "
        f"{info['python']}, numpy {info['numpy']}, numba {info['numba']}. The machine was shared "
        "with other work: the 1-minute load average before each run is in the last column "
        f"(over {info['cores']} cores), so the ratio of runs made back to back is what counts.",
        "",
        f"Data: synthetic sessions of {N_MARKERS} markers at {FRAME_RATE:g} fps (rigid head "
        "motion, 10 deforming markers, 0.05 mm noise, 0.2 % occluded samples), as C3D. "
        "Streamed: one child process `python -m wcme stabilize FILE -o OUT` writing every "
        "output format (npz, pose CSV, stabilized C3D and TRC), timed from start to exit; peak "
        "memory is its peak resident set size. In memory: `wcme.estimate` on the same frames, "
        f"already read, with the command's options, in another child. {repeat} runs of each, "
        "alternating; medians (best in brackets).",
        "",
        "| frames | duration | streamed frames/s | in memory frames/s | ratio | streamed wall (s) "
        "| peak memory (MB) | load averages |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | :--- |",
    ]
    for row in rows:
        lines.append(
            f"| {row['frames']:,} | {row['minutes']:g} min | {row['streamed_frames_per_second_median']:,} "
            f"({row['streamed_frames_per_second_best']:,}) | {row['in_memory_frames_per_second_median']:,} "
            f"({row['in_memory_frames_per_second_best']:,}) | {row['ratio_median']:.2f} "
            f"({row['ratio_of_best']:.2f}) | {row['streamed_seconds_median']:g} | {row['peak_rss_mb']:g} | "
            + ", ".join(f"{x:g}" for x in row["load_averages"])
            + " |"
        )
    lines += [
        "",
        f"Goals on {verdicts['frames']:,} frames: streamed at least {GOAL_RATIO:.0%} of in memory: "
        f"{verdicts['ratio_median']:.0%}, {said[verdicts['ratio_met']]}; peak memory under "
        f"{GOAL_PEAK_MB} MB: {verdicts['peak_rss_mb']:g} MB, {said[verdicts['peak_met']]}; an hour "
        f"(720,000 frames) in under {GOAL_HOUR_SECONDS} s: {verdicts['hour_seconds_median']:g} s at "
        f"the median streamed rate, {said[verdicts['hour_met']]}. CPU seconds (user + system) of "
        "the estimate in memory over those of the whole streamed run, a measure less sensitive to "
        "the load: "
        + ", ".join(f"{row['frames']:,} frames {row['ratio_cpu_median']:.2f}" for row in rows)
        + ".",
        "",
        "Outputs (MB): "
        + "; ".join(
            f"{row['frames']:,} frames: "
            + ", ".join(f"{_label(name, row['frames'])} {size:g}" for name, size in row["output_mb"].items())
            for row in rows
        ),
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
