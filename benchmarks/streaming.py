#!/usr/bin/env python3
"""Can ``wcme stabilize`` handle an hour of capture? Peak memory and frames/s of a streamed C3D run.

Run from the repository root (about 10 minutes here for the default sizes):

    .venv/bin/python benchmarks/streaming.py             # writes benchmarks/streaming_results.{json,md}
    .venv/bin/python benchmarks/streaming.py --quick     # 7,200 and 72,000 frames, writes nothing

What it does, in one run:

1. writes a synthetic capture of 41 markers (a face-sized marker layout
   moving rigidly, 10 markers also deforming, 0.05 mm noise, a few occluded
   samples) at 200 fps as a C3D file in a temporary folder (never in the
   repository), a chunk of frames at a time, for each size (default 72,000
   frames = 6 minutes and 720,000 frames = 1 hour);
2. runs ``python -m wcme stabilize FILE -o OUT`` on it as a child process
   with every output format (npz, pose CSV, stabilised C3D and TRC) and the
   default chunk, and measures the child's wall time and peak resident memory
   (``os.wait4``'s ``ru_maxrss``);
3. reports frames/s, peak memory, and how the two sizes compare (memory should
   not grow with the length, time should grow in proportion).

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


def run_stabilize(source: Path, out: Path) -> dict:
    """Run the command as a child; its wall time, peak RSS and exit status."""
    command = [sys.executable, "-m", "wcme", "stabilize", str(source), "-o", str(out)]
    env = dict(os.environ)
    begin = time.perf_counter()
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - begin
    stderr = child.stderr.read().decode(errors="replace")
    child.stderr.close()
    child.returncode = os.waitstatus_to_exitcode(status)
    # the command's summary line, without the output paths (temporary folders)
    summary = [line.split("; wrote ")[0] for line in stderr.splitlines() if line.startswith(source.name)]
    return dict(
        seconds=round(wall, 1),
        peak_rss_mb=round(usage.ru_maxrss / 1024, 1),
        exit_status=child.returncode,
        summary=summary[-1] if summary else stderr[-400:],
    )


def _label(name: str, n_frames: int) -> str:
    """``out_72000_pose.csv`` -> ``pose.csv``."""
    return name[len(f"out_{n_frames}") :].lstrip("_.")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes, writes nothing")
    parser.add_argument("--sizes", type=int, nargs="+", help="frame counts to run")
    arguments = parser.parse_args(argv)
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
            result = run_stabilize(source, folder / f"out_{n_frames}")
            outputs = {
                p.name: round(p.stat().st_size / 1e6, 1) for p in sorted(folder.glob(f"out_{n_frames}*"))
            }
            row = dict(
                frames=n_frames,
                minutes=round(n_frames / FRAME_RATE / 60, 1),
                markers=N_MARKERS,
                input_mb=round(source.stat().st_size / 1e6, 1),
                seconds_to_write_input=round(written, 1),
                **result,
                frames_per_second=round(n_frames / result["seconds"]),
                output_mb=outputs,
            )
            rows.append(row)
            print(json.dumps(row), flush=True)
            for path in folder.iterdir():
                path.unlink()
    report = dict(machine=info, frame_rate=FRAME_RATE, rows=rows)
    if arguments.quick:
        return 0
    (HERE / "streaming_results.json").write_text(json.dumps(report, indent=1) + "\n")
    lines = [
        "# Streaming benchmark: `wcme stabilize` on long C3D captures",
        "",
        f"Written by `python benchmarks/streaming.py` on {info['date']}: {info['cpu']}, "
        f"{info['cores']} cores, {info['memory_gb']} GB, {info['system']}, Python "
        f"{info['python']}, numpy {info['numpy']}, numba {info['numba']}; load average at start "
        f"{info['load_average_at_start']} (the machine was shared with other work).",
        "",
        f"Data: synthetic sessions of {N_MARKERS} markers at {FRAME_RATE:g} fps (rigid head "
        "motion, 10 deforming markers, 0.05 mm noise, 0.2 % occluded samples), as C3D. One "
        "child process `python -m wcme stabilize FILE -o OUT` per size, writing every output "
        "format; peak memory is the child's peak resident set size.",
        "",
        "| frames | duration | input C3D (MB) | wall time (s) | frames/s | peak memory (MB) |",
        "| ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        lines.append(
            f"| {row['frames']:,} | {row['minutes']:g} min | {row['input_mb']:g} | "
            f"{row['seconds']:g} | {row['frames_per_second']:,} | "
            f"{row['peak_rss_mb']:g} |"
        )
    if len(rows) >= 2:
        a, b = rows[0], rows[-1]
        lines += [
            "",
            f"From {a['frames']:,} to {b['frames']:,} frames ({b['frames'] / a['frames']:g}×): "
            f"wall time × {b['seconds'] / a['seconds']:.2f}, peak memory × "
            f"{b['peak_rss_mb'] / a['peak_rss_mb']:.2f}.",
        ]
    lines += [
        "",
        "Outputs (MB): "
        + "; ".join(
            f"{row['frames']:,} frames: "
            + ", ".join(f"{_label(name, row['frames'])} {size:g}" for name, size in row["output_mb"].items())
            for row in rows
        ),
        "",
    ]
    (HERE / "streaming_results.md").write_text("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
