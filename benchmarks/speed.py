#!/usr/bin/env python3
"""How fast is wcme.estimate, against the straightforward per-frame loop? And its memory?

Run from the repository root (about 3-5 minutes here):

    python benchmarks/speed.py            # the full benchmark, writes benchmarks/results.{json,md}
    python benchmarks/speed.py --quick    # a smaller run for a first look (writes nothing)

What it does, all in one run on the same data (the paper's synthetic test,
651 vertices, ``wcme.synthetic.make_sequence``):

1. times ``wcme.estimate`` (the vectorised, chunked fast path), the per-frame
   loop ``wcme.reference.estimate`` (one frame at a time, one closed-form SVD
   solve per weight iteration) and the same loop with scipy's
   ``Rotation.align_vectors`` as the closed-form solve; prints frames/s, the
   ratios, the largest differences in rotation and translation, and peak
   memory (tracemalloc, numpy's allocations included);
2. a long synthetic capture (default 120,000 frames: 10 minutes at 200 fps,
   the 2,000-frame sequence repeated): peak extra memory of ``wcme.estimate``
   for several ``chunk_size`` values, and on a shorter capture that the peak
   depends on ``chunk_size`` and not on the capture length;
3. that chunked and unchunked results are identical.

Timings are the best of ``--repeats`` runs (the machine may be shared).
Benchmarks are not tests: the unit tests only check that the fast path equals
the loop and that chunking changes nothing (tests/test_speed_equivalence.py).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import tracemalloc
from datetime import date
from pathlib import Path

import numpy as np
import scipy

import wcme
from wcme import reference as loop
from wcme.synthetic import make_sequence

HERE = Path(__file__).resolve().parent


def machine() -> dict:
    """What the numbers were measured on."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    memory_gb = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                memory_gb = round(int(line.split()[1]) / 1024 ** 2, 1)
    except OSError:
        pass
    return dict(cpu=cpu, cores=os.cpu_count(), memory_gb=memory_gb,
                system=f"{platform.system()} {platform.release()}",
                python=platform.python_version(), numpy=np.__version__, scipy=scipy.__version__,
                load_average_at_start=load, date=date.today().isoformat())


def timed(function, repeats: int):
    """Best wall time over ``repeats`` calls, and the last result."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def peak_memory(function):
    """Peak traced memory (bytes) during one call, and its result."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    try:
        result = function()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak, result


def result_bytes(result) -> int:
    """Size of the arrays a MotionEstimate returns (they are output, not working memory)."""
    return sum(getattr(result, name).nbytes for name in
               ("rotation", "translation", "weights", "rigid", "residuals", "iterations",
                "converged", "floor_hit", "missing"))


def largest_difference(a, b) -> dict:
    return dict(rotation=float(np.abs(a.rotation - b.rotation).max()),
                translation_m=float(np.abs(a.translation - b.translation).max()),
                rigid_sets_differ_in_frames=int((a.rigid != b.rigid).any(axis=1).sum()),
                iterations_differ_in_frames=int((a.iterations != b.iterations).sum()))


def speed(n_frames: int, loop_frames: int, repeats: int, seed: int) -> dict:
    sequence = make_sequence(np.random.default_rng(seed), n_frames=n_frames)
    reference, frames = sequence.reference, sequence.frames
    loop_frames = min(loop_frames, n_frames)
    wcme.estimate(reference, frames[:50])  # warm up imports and caches

    rows = {}
    seconds, fast = timed(lambda: wcme.estimate(reference, frames), repeats)
    rows["wcme.estimate"] = dict(frames=n_frames, seconds=seconds, frames_per_s=n_frames / seconds)
    seconds, per_frame = timed(lambda: loop.estimate(reference, frames[:loop_frames]), 1)
    rows["per-frame loop (numpy SVD)"] = dict(frames=loop_frames, seconds=seconds,
                                              frames_per_s=loop_frames / seconds)
    seconds, scipy_loop = timed(
        lambda: loop.estimate(reference, frames[:loop_frames], rotation_fit="align_vectors"), 1)
    rows["per-frame loop (scipy align_vectors)"] = dict(frames=loop_frames, seconds=seconds,
                                                        frames_per_s=loop_frames / seconds)
    fast_part = fast
    if loop_frames < n_frames:
        fast_part = wcme.estimate(reference, frames[:loop_frames])
    iterations = fast.iterations
    for name, row in rows.items():
        row["speed_up_of_wcme_estimate"] = rows["wcme.estimate"]["frames_per_s"] / row["frames_per_s"]
    for name, function in [
        ("wcme.estimate", lambda: wcme.estimate(reference, frames[:loop_frames])),
        ("per-frame loop (numpy SVD)", lambda: loop.estimate(reference, frames[:loop_frames])),
    ]:
        peak, result = peak_memory(function)
        rows[name]["peak_memory_mb"] = peak / 1e6
        rows[name]["peak_memory_mb_frames"] = loop_frames
        rows[name]["output_mb"] = result_bytes(result) / 1e6
    return dict(
        n_frames=n_frames, n_points=reference.shape[0], loop_frames=loop_frames,
        weight_iterations=dict(mean=float(iterations.mean()), median=float(np.median(iterations)),
                               max=int(iterations.max()),
                               fits_per_s=float((iterations.sum() + n_frames)
                                                / rows["wcme.estimate"]["seconds"])),
        methods=rows,
        difference_to_loop=largest_difference(fast_part, per_frame),
        difference_to_scipy_loop=largest_difference(fast_part, scipy_loop),
        sequence=dict(seed=seed, maker="wcme.synthetic.make_sequence", noise_m=sequence.noise),
    )


def memory(long_frames: int, chunk_sizes, seed: int) -> dict:
    base = make_sequence(np.random.default_rng(seed), n_frames=2000)
    reference = base.reference
    repeats = -(-long_frames // 2000)
    capture = np.tile(base.frames, (repeats, 1, 1))[:long_frames]
    input_mb = capture.nbytes / 1e6
    rows = []
    for chunk_size in chunk_sizes:
        start = time.perf_counter()
        peak, result = peak_memory(lambda: wcme.estimate(reference, capture, chunk_size=chunk_size))
        seconds = time.perf_counter() - start
        output = result_bytes(result)
        rows.append(dict(chunk_size=chunk_size, frames=long_frames, seconds=seconds,
                         peak_mb=peak / 1e6, output_mb=output / 1e6,
                         peak_extra_mb=(peak - output) / 1e6))
        print(f"  {long_frames} frames, chunk_size {chunk_size}: peak extra memory "
              f"{(peak - output) / 1e6:.1f} MB (outputs {output / 1e6:.0f} MB, input "
              f"{input_mb:.0f} MB not copied), {seconds:.1f} s", flush=True)
        del result
    # the same chunk size on a capture a tenth as long: the extra memory stays the same
    short = capture[: max(long_frames // 10, 2000)]
    peak, result = peak_memory(lambda: wcme.estimate(reference, short, chunk_size=chunk_sizes[0]))
    rows.append(dict(chunk_size=chunk_sizes[0], frames=short.shape[0], peak_mb=peak / 1e6,
                     output_mb=result_bytes(result) / 1e6,
                     peak_extra_mb=(peak - result_bytes(result)) / 1e6))
    print(f"  {short.shape[0]} frames, chunk_size {chunk_sizes[0]}: peak extra memory "
          f"{rows[-1]['peak_extra_mb']:.1f} MB", flush=True)
    return dict(input_mb=input_mb, runs=rows)


def chunking_identical(seed: int) -> dict:
    sequence = make_sequence(np.random.default_rng(seed), n_frames=1000)
    whole = wcme.estimate(sequence.reference, sequence.frames, chunk_size=1000)
    same = {}
    for chunk_size in (1, 37, 256):
        part = wcme.estimate(sequence.reference, sequence.frames, chunk_size=chunk_size)
        same[str(chunk_size)] = all(
            np.array_equal(getattr(part, name), getattr(whole, name))
            for name in ("rotation", "translation", "weights", "rigid", "iterations"))
    return same


def markdown(results: dict) -> str:
    m, s = results["machine"], results["speed"]
    lines = [
        "# WCME speed benchmark",
        "",
        f"Written by `python benchmarks/speed.py` on {m['date']}: {m['cpu']}, {m['cores']} cores, "
        f"{m['memory_gb']} GB, {m['system']}, Python {m['python']}, numpy {m['numpy']}, "
        f"scipy {m['scipy']}; load average at start {m['load_average_at_start']} "
        "(the machine was shared, so timings are the best of several runs).",
        "",
        f"Data: the synthetic test sequence, {s['n_frames']} frames × {s['n_points']} vertices "
        f"(the loops on the first {s['loop_frames']} frames). Weight iterations per frame: "
        f"mean {s['weight_iterations']['mean']:.1f}, median {s['weight_iterations']['median']:.0f}, "
        f"max {s['weight_iterations']['max']}.",
        "",
        "| method | frames | frames/s | wcme.estimate is faster by | peak memory (MB) |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, row in s["methods"].items():
        memory_text = (f"{row['peak_memory_mb']:.0f} ({row['peak_memory_mb_frames']} frames)"
                       if "peak_memory_mb" in row else "")
        lines.append(f"| {name} | {row['frames']} | {row['frames_per_s']:.0f} | "
                     f"{row['speed_up_of_wcme_estimate']:.1f}× | {memory_text} |")
    d = s["difference_to_loop"]
    lines += [
        "",
        f"Largest difference to the per-frame loop: rotation {d['rotation']:.1e}, translation "
        f"{d['translation_m']:.1e} m; rigid sets differ in {d['rigid_sets_differ_in_frames']} frames, "
        f"iteration counts in {d['iterations_differ_in_frames']}.",
        "",
        "## Memory on a long capture",
        "",
        f"Input {results['memory']['input_mb']:.0f} MB (not copied). Peak extra memory is the "
        "traced peak minus the returned arrays.",
        "",
        "| frames | chunk_size | peak extra memory (MB) | returned arrays (MB) |",
        "| ---: | ---: | ---: | ---: |",
    ]
    for row in results["memory"]["runs"]:
        lines.append(f"| {row['frames']} | {row['chunk_size']} | {row['peak_extra_mb']:.1f} | "
                     f"{row['output_mb']:.0f} |")
    lines += ["", "Chunked results identical to unchunked (chunk sizes 1, 37, 256 against 1000 "
              f"frames at once): {results['chunking_identical']}.", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--loop-frames", type=int, default=2000,
                        help="frames for the per-frame loops (they are slow)")
    parser.add_argument("--long-frames", type=int, default=120_000)
    parser.add_argument("--chunk-sizes", type=int, nargs="+", default=[256, 64, 1024])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true",
                        help="500 frames, loops on 300, a 20,000-frame capture; writes nothing")
    args = parser.parse_args(argv)
    if args.quick:
        args.frames, args.loop_frames, args.long_frames = 500, 300, 20_000
    results = dict(machine=machine())
    print("machine:", json.dumps(results["machine"]), flush=True)
    results["speed"] = speed(args.frames, args.loop_frames, args.repeats, args.seed)
    for name, row in results["speed"]["methods"].items():
        print(f"{name:40s} {row['frames_per_s']:8.0f} frames/s   wcme.estimate "
              f"{row['speed_up_of_wcme_estimate']:5.1f}x faster", flush=True)
    print("difference to the loop:", results["speed"]["difference_to_loop"], flush=True)
    print("memory:", flush=True)
    results["memory"] = memory(args.long_frames, args.chunk_sizes, args.seed)
    results["chunking_identical"] = chunking_identical(args.seed)
    print("chunked == unchunked:", results["chunking_identical"], flush=True)
    if not args.quick:
        (HERE / "results.json").write_text(json.dumps(results, indent=2) + "\n")
        (HERE / "results.md").write_text(markdown(results))
        print(f"wrote {HERE.name}/results.json and {HERE.name}/results.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
