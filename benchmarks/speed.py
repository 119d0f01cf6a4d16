#!/usr/bin/env python3
"""How fast is wcme.estimate, against the straightforward per-frame loop? And its memory?

Run from the repository root (about 3-5 minutes here):

    python benchmarks/speed.py            # the full benchmark, writes benchmarks/results.{json,md}
    python benchmarks/speed.py --quick    # a smaller run for a first look (writes nothing)

(with the workbook's environment: ``.venv/bin/python`` after ``python3 tasks.py setup``).

What it does, all in one run on the same data (the paper's synthetic test,
651 vertices, ``wcme.synthetic.make_sequence``):

1. times ``wcme.estimate`` with its compiled numba backend (the default when
   numba imports) and with its vectorised numpy backend, each with its default
   worker threads and with one, the per-frame
   loop ``wcme.reference.estimate`` (one frame at a time, one closed-form SVD
   solve per weight iteration) and the same loop with scipy's
   ``Rotation.align_vectors`` as the closed-form solve; prints frames/s, the
   ratios, the largest differences in rotation and translation, and peak
   memory (tracemalloc, numpy's allocations included);
2. peak extra memory of ``wcme.estimate`` (each backend) for several ``chunk_size`` values
   on a 12,000-frame capture, and on a long one (default 120,000 frames: 10
   minutes at 200 fps, the 2,000-frame sequence repeated): the peak follows
   ``chunk_size``, not the capture length;
3. that chunked and unchunked results are identical;
4. times ``wcme.estimate_sequence`` (beyond the paper: the rigid points chosen
   from the whole sequence; both its methods) against ``wcme.estimate`` on the
   same frames, in the same run, with a verdict on the goal of at least 1/5 of
   ``wcme.estimate``'s throughput for the default (``--sequence-only`` runs
   just this part and writes nothing).

Timings are the best of ``--repeats`` runs (one fewer for the slow loops; the
machine may be shared).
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
from scipy.spatial.transform import Rotation

import wcme
from wcme import reference as loop
from wcme.goal_data import SEQUENCE_SPEED
from wcme.motion import PER_FRAME_FIELDS, usable_points
from wcme.screen import FrameScreen
from wcme.synthetic import make_sequence

HERE = Path(__file__).resolve().parent


def numba_version():
    """numba's version, or None when it does not import (then only the numpy backend runs)."""
    try:
        import numba
    except ImportError:
        return None
    return numba.__version__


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
                memory_gb = round(int(line.split()[1]) / 1024**2, 1)
    except OSError:
        pass
    return dict(
        cpu=cpu,
        cores=os.cpu_count(),
        memory_gb=memory_gb,
        system=f"{platform.system()} {platform.release()}",
        python=platform.python_version(),
        numpy=np.__version__,
        scipy=scipy.__version__,
        numba=numba_version(),
        load_average_at_start=load,
        date=date.today().isoformat(),
    )


def timed(function, repeats: int, spread: list | None = None):
    """Best wall time over ``repeats`` calls, and the last result (every time appended to ``spread``)."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        seconds = time.perf_counter() - start
        best = min(best, seconds)
        if spread is not None:
            spread.append(seconds)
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
    return sum(
        getattr(result, name).nbytes
        for name in PER_FRAME_FIELDS[:-1]  # status is a string array, not counted
    )


def largest_difference(a, b) -> dict:
    angle = Rotation.from_matrix(a.rotation @ b.rotation.transpose(0, 2, 1)).magnitude()
    return dict(
        rotation=float(np.abs(a.rotation - b.rotation).max()),
        rotation_deg=float(np.degrees(angle).max()),
        translation_m=float(np.abs(a.translation - b.translation).max()),
        rigid_sets_differ_in_frames=int((a.rigid != b.rigid).any(axis=1).sum()),
        iterations_differ_in_frames=int((a.iterations != b.iterations).sum()),
    )


def speed(n_frames: int, repeats: int, seed: int) -> dict:
    sequence = make_sequence(np.random.default_rng(seed), n_frames=n_frames)
    reference, frames = sequence.reference, sequence.frames
    start = time.perf_counter()
    wcme.estimate(reference, frames[:50])  # warm up imports and caches (and load the kernel)
    first_call_s = time.perf_counter() - start
    workers = wcme.estimator.worker_count(None, n_frames, wcme.estimator.DEFAULT_CHUNK_SIZE)
    backends = ["numba", "numpy"] if numba_version() else ["numpy"]
    runs = {}
    for backend in backends:
        runs[f"wcme.estimate, {backend} (default: {workers} worker threads)"] = lambda backend=backend: (
            wcme.estimate(reference, frames, backend=backend)
        )
        runs[f"wcme.estimate, {backend} (workers=1)"] = lambda backend=backend: wcme.estimate(
            reference, frames, backend=backend, workers=1
        )
    anderson = "anderson" if numba_version() else None
    if anderson:
        runs[f"wcme.estimate, numba + anderson (default: {workers} worker threads)"] = lambda: wcme.estimate(
            reference, frames, acceleration="anderson"
        )
        runs["wcme.estimate, numba + anderson (workers=1)"] = lambda: wcme.estimate(
            reference, frames, acceleration="anderson", workers=1
        )
    runs.update(
        {
            "per-frame loop (numpy SVD)": lambda: loop.estimate(reference, frames),
            "per-frame loop (scipy align_vectors)": lambda: loop.estimate(
                reference, frames, rotation_fit="align_vectors"
            ),
        }
    )
    rows, results = {}, {}
    # the frame screen (wcme.screen.FrameScreen) that every estimator runs before any fit
    finite = np.isfinite(reference).all(axis=1)
    screen = FrameScreen(reference, finite)
    screen_seconds, _ = timed(
        lambda: [
            screen.screen(frames[start : start + 256], usable_points(frames[start : start + 256], finite))
            for start in range(0, n_frames, 256)
        ],
        repeats,
    )
    print(f"  frame screen alone: {n_frames / screen_seconds:.0f} frames/s", flush=True)
    for name, function in runs.items():
        spread = []
        seconds, results[name] = timed(
            function, max(repeats, FAST_REPEATS) if name.startswith("wcme") else max(1, repeats - 1), spread
        )
        rows[name] = dict(
            frames=n_frames,
            seconds=seconds,
            frames_per_s=n_frames / seconds,
            median_seconds=float(np.median(spread)),
            runs=len(spread),
        )
        print(f"  {name}: {n_frames / seconds:.0f} frames/s", flush=True)
    loop_name = "per-frame loop (numpy SVD)"
    for row in rows.values():
        row["speed_up_over_per_frame_loop"] = row["frames_per_s"] / rows[loop_name]["frames_per_s"]
        # the typical run against the typical run of the loop (the best is the headline)
        row["median_speed_up"] = rows[loop_name]["median_seconds"] / row["median_seconds"]
    memory_frames = min(n_frames, 500)
    for name, function in [
        *[
            (
                f"wcme.estimate, {backend} (workers=1)",
                lambda backend=backend: wcme.estimate(
                    reference, frames[:memory_frames], workers=1, backend=backend
                ),
            )
            for backend in backends
        ],
        (loop_name, lambda: loop.estimate(reference, frames[:memory_frames])),
    ]:
        peak, result = peak_memory(function)
        rows[name]["peak_memory_mb"] = peak / 1e6
        rows[name]["peak_memory_frames"] = memory_frames
        rows[name]["output_mb"] = result_bytes(result) / 1e6
    fast = results[next(iter(runs))]
    numpy_fast = results[f"wcme.estimate, numpy (default: {workers} worker threads)"]
    accelerated = {}
    if anderson:
        quick = results[f"wcme.estimate, numba + anderson (default: {workers} worker threads)"]
        accelerated = dict(
            difference_to_loop=largest_difference(quick, results[loop_name]),
            iterations=dict(
                mean=float(quick.iterations.mean()),
                median=float(np.median(quick.iterations)),
                max=int(quick.iterations.max()),
            ),
            fewer_iterations=float(results[loop_name].iterations.sum() / quick.iterations.sum()),
            tolerances=tolerance_sweep(reference, frames[: min(n_frames, 500)]),
        )
    return dict(
        n_frames=n_frames,
        n_points=reference.shape[0],
        workers=workers,
        default_backend=backends[0],
        first_call_s=first_call_s,
        weight_iterations=dict(
            mean=float(fast.iterations.mean()),
            median=float(np.median(fast.iterations)),
            max=int(fast.iterations.max()),
        ),
        methods=rows,
        screen=dict(seconds=screen_seconds, frames_per_s=n_frames / screen_seconds),
        anderson=accelerated,
        difference_to_loop=largest_difference(fast, results[loop_name]),
        numpy_backend_difference_to_loop=largest_difference(numpy_fast, results[loop_name]),
        difference_to_scipy_loop=largest_difference(fast, results["per-frame loop (scipy align_vectors)"]),
        sequence=dict(seed=seed, maker="wcme.synthetic.make_sequence", noise_m=sequence.noise),
    )


#: Tolerances of the acceleration check: the default, then finer ones, down to where both loops
#: stop within 1e-7 degrees of the exact fixed point (the default tolerance leaves about 1e-6).
SWEEP_TOLERANCES = (1e-8, 1e-9, 1e-10, 1e-11, 1e-12)

#: History depths of the sweep: the default and one more.
SWEEP_DEPTHS = (wcme.estimator.DEFAULT_ANDERSON_DEPTH, wcme.estimator.DEFAULT_ANDERSON_DEPTH + 1)


def tolerance_sweep(reference, frames) -> list:
    """Anderson against the per-frame loop at each tolerance of :data:`SWEEP_TOLERANCES`.

    Per tolerance: how many times fewer weighted fits (each depth of :data:`SWEEP_DEPTHS`), the
    frames whose rigid sets differ, the largest rotation difference to the per-frame loop at
    the same tolerance, and each loop's largest distance to the exact fixed point (the plain
    loop at ``tol=1e-14``).
    """
    exact = wcme.estimate(reference, frames, tol=1e-14, max_iterations=100_000)
    rows = []
    for tol in SWEEP_TOLERANCES:
        plain = loop.estimate(reference, frames, tol=tol)
        row = dict(
            tol=tol,
            frames=int(frames.shape[0]),
            plain_fits_per_frame=float(plain.iterations.mean()),
            plain_to_exact_deg=largest_difference(plain, exact)["rotation_deg"],
        )
        for depth in SWEEP_DEPTHS:
            fast = wcme.estimate(reference, frames, tol=tol, acceleration="anderson", anderson_depth=depth)
            difference = largest_difference(fast, plain)
            row[f"depth_{depth}"] = dict(
                fewer_fits=float(plain.iterations.sum() / fast.iterations.sum()),
                rigid_sets_differ_in_frames=difference["rigid_sets_differ_in_frames"],
                rotation_to_plain_deg=difference["rotation_deg"],
                to_exact_deg=largest_difference(fast, exact)["rotation_deg"],
            )
        rows.append(row)
        print(f"  tolerance {tol:g}: {row}", flush=True)
    return rows


#: The acceleration goal: the same rigid sets as the plain loop, rotations within this many
#: degrees of it, and at least :data:`GOAL_FEWER_FITS` times fewer weighted fits.
GOAL_ROTATION_DEG = 1e-7
GOAL_FEWER_FITS = 2.0


def acceleration_verdict(rows, default_fewer, default_rotation_deg) -> str:
    """One paragraph: from which tolerance on each depth meets the acceleration goal, if any."""
    parts = []
    for depth in SWEEP_DEPTHS:
        met = [
            row
            for row in rows
            if row[f"depth_{depth}"]["rigid_sets_differ_in_frames"] == 0
            and row[f"depth_{depth}"]["rotation_to_plain_deg"] < GOAL_ROTATION_DEG
            and row[f"depth_{depth}"]["fewer_fits"] >= GOAL_FEWER_FITS
        ]
        label = "the default depth" if depth == SWEEP_DEPTHS[0] else f"depth {depth}"
        if met:
            first = met[0]
            parts.append(
                f"with {label} from tol={first['tol']:g} on ({first[f'depth_{depth}']['fewer_fits']:.2f} "
                "times fewer fits there)"
            )
        else:
            parts.append(f"with {label} at none of these tolerances")
    return (
        f"The goal (the same rigid sets, rotations within {GOAL_ROTATION_DEG:g} degrees of the plain "
        f"loop, at least {GOAL_FEWER_FITS:g} times fewer fits) is met " + " and ".join(parts) + ". "
        f"At the default tolerance it is not: {default_fewer:.2f} times fewer fits, and rotations "
        f"{default_rotation_deg:.1e} degrees apart, since each loop stops about 1e-6 degrees from "
        "the fixed point; each finer decade of tolerance costs the plain loop about 3.6 more fits "
        "and the accelerated one fewer, so the ratio grows as the tolerance shrinks."
    )


#: The speed goal: wcme.estimate at least this many times as fast as the per-frame loop.
GOAL_SPEED_UP = 60.0


def speed_verdict(methods) -> str:
    """Which configurations of wcme.estimate on every core reach :data:`GOAL_SPEED_UP`."""
    rows = {name: row for name, row in methods.items() if name.startswith("wcme") and "workers=1" not in name}
    reached = [name for name, row in rows.items() if row["speed_up_over_per_frame_loop"] >= GOAL_SPEED_UP]
    missed = [name for name in rows if name not in reached]

    def listed(names):
        return "; ".join(
            f"{name} (best runs {rows[name]['speed_up_over_per_frame_loop']:.1f}×, median runs "
            f"{rows[name].get('median_speed_up', float('nan')):.1f}×)"
            for name in names
        )

    return (
        f"Goal: at least {GOAL_SPEED_UP:g}× the per-frame loop on every core. Reached (best runs) by: "
        + (listed(reached) or "none")
        + ". Not reached by: "
        + (listed(missed) or "none")
        + "."
    )


#: Best of at least this many calls for the fast methods (a tenth of a second each: the
#: minimum over more calls is steadier on a shared machine); the slow loops get --repeats - 1.
FAST_REPEATS = 10


def memory(long_frames: int, short_frames: int, chunk_sizes, seed: int) -> dict:
    """Peak extra memory of wcme.estimate (one worker, each backend) on long captures.

    tracemalloc sees numpy's allocations but not those numba's compiled code
    makes itself (a few arrays of N values per kernel call, freed at its end).
    """
    base = make_sequence(np.random.default_rng(seed), n_frames=2000)
    reference = base.reference
    repeats = -(-long_frames // 2000)
    capture = np.tile(base.frames, (repeats, 1, 1))[:long_frames]
    rows = []

    def run(frames, chunk_size, backend):
        start = time.perf_counter()
        peak, result = peak_memory(
            lambda: wcme.estimate(reference, frames, chunk_size=chunk_size, workers=1, backend=backend)
        )
        seconds = time.perf_counter() - start
        output = result_bytes(result)
        rows.append(
            dict(
                backend=backend,
                chunk_size=chunk_size,
                frames=frames.shape[0],
                seconds=seconds,
                input_mb=frames.nbytes / 1e6,
                peak_mb=peak / 1e6,
                output_mb=output / 1e6,
                peak_extra_mb=(peak - output) / 1e6,
            )
        )
        print(
            f"  {backend}, {frames.shape[0]} frames, chunk_size {chunk_size}: peak extra memory "
            f"{(peak - output) / 1e6:.1f} MB (returned arrays {output / 1e6:.0f} MB, input "
            f"{frames.nbytes / 1e6:.0f} MB not copied), {seconds:.1f} s",
            flush=True,
        )

    for backend in ["numba", "numpy"] if numba_version() else ["numpy"]:
        for chunk_size in chunk_sizes:  # the bound follows chunk_size ...
            run(capture[:short_frames], chunk_size, backend)
        run(capture, chunk_sizes[0], backend)  # ... and not the length of the capture
    return dict(runs=rows)


def chunking_identical(seed: int) -> dict:
    sequence = make_sequence(np.random.default_rng(seed), n_frames=1000)
    whole = wcme.estimate(sequence.reference, sequence.frames, chunk_size=1000)
    same = {}
    for chunk_size in (1, 37, 256):
        part = wcme.estimate(sequence.reference, sequence.frames, chunk_size=chunk_size)
        same[str(chunk_size)] = all(
            np.array_equal(getattr(part, name), getattr(whole, name))
            for name in ("rotation", "translation", "weights", "rigid", "iterations")
        )
    return same


#: The speed goal of wcme.estimate_sequence: at least this share of wcme.estimate's throughput
#: (the ledger's rule, figures/goals.csv).
SEQUENCE_GOAL_SHARE = SEQUENCE_SPEED.holds


def sequence_timing(n_frames: int, repeats: int, seed: int) -> dict:
    """frames/s of wcme.estimate_sequence (both methods) and wcme.estimate on the same frames."""
    sequence = make_sequence(np.random.default_rng(seed), n_frames=n_frames)
    reference, frames = sequence.reference, sequence.frames
    wcme.estimate_sequence(reference, frames[:50])  # warm up (kernel, imports)
    rows = {}
    for name, function in (
        ("wcme.estimate", lambda: wcme.estimate(reference, frames)),
        ("wcme.estimate_sequence", lambda: wcme.estimate_sequence(reference, frames)),
        (
            'wcme.estimate_sequence, method="denoised"',
            lambda: wcme.estimate_sequence(reference, frames, method="denoised"),
        ),
    ):
        spread = []
        seconds, _ = timed(function, repeats, spread)
        rows[name] = dict(
            frames=n_frames,
            seconds=seconds,
            frames_per_s=n_frames / seconds,
            median_seconds=float(np.median(spread)),
        )
        print(f"  {name}: {n_frames / seconds:.0f} frames/s", flush=True)
    ratio = rows["wcme.estimate_sequence"]["seconds"] / rows["wcme.estimate"]["seconds"]
    median_ratio = rows["wcme.estimate_sequence"]["median_seconds"] / rows["wcme.estimate"]["median_seconds"]
    return dict(
        machine=machine(),
        n_frames=n_frames,
        n_points=reference.shape[0],
        methods=rows,
        sequence_over_per_frame_time=ratio,
        throughput_share=1 / ratio,
        median_throughput_share=1 / median_ratio,
        repeats=repeats,
        goal_share=SEQUENCE_GOAL_SHARE,
        goal_met=bool(min(1 / ratio, 1 / median_ratio) >= SEQUENCE_GOAL_SHARE),
    )


def sequence_markdown(timing: dict) -> str:
    """The estimate_sequence section of the report."""
    timed = timing.get("machine")
    when = (
        f" Timed on {timed['date']}, load average at start {timed['load_average_at_start']}." if timed else ""
    )
    lines = [
        "## wcme.estimate_sequence (beyond the paper)",
        "",
        f"The same synthetic sequence, {timing['n_frames']} frames × {timing['n_points']} "
        f"vertices, default options of each (best of the runs).{when}",
        "",
        "| method | frames/s | seconds |",
        "| --- | ---: | ---: |",
    ]
    for name, row in timing["methods"].items():
        lines.append(f"| {name} | {row['frames_per_s']:.0f} | {row['seconds']:.2f} |")
    share = timing.get("throughput_share", 1 / timing["sequence_over_per_frame_time"])
    median = timing.get("median_throughput_share", share)
    goal = timing.get("goal_share", SEQUENCE_GOAL_SHARE)
    verdict = "reached" if min(share, median) >= goal else "not reached"
    lines += [
        "",
        f'The default (`method="energy"`) runs at {share:.2f} of per-frame WCME\'s throughput '
        f"in the best runs and {median:.2f} in the median runs of {timing.get('repeats', 'several')} "
        f"({timing['sequence_over_per_frame_time']:.1f} times as long): one WCME pass, then "
        "rounds of a randomized SVD of the compensated sequence and one least-squares fit, "
        "until the chosen set no longer changes. "
        f"Goal: at least {goal:.2g} of it in both; {verdict}.",
        "",
    ]
    return "\n".join(lines)


def markdown(results: dict) -> str:
    m, s = results["machine"], results["speed"]
    lines = [
        "# WCME speed benchmark",
        "",
        f"Written by `python benchmarks/speed.py` on {m['date']}: {m['cpu']}, {m['cores']} cores, "
        f"{m['memory_gb']} GB, {m['system']}, Python {m['python']}, numpy {m['numpy']}, "
        f"scipy {m['scipy']}, numba {m.get('numba')}; "
        f"load average at start {m['load_average_at_start']} (the machine "
        "was shared with other work; timings are the best of several runs).",
        "",
        f"Data: the synthetic test sequence, {s['n_frames']} frames × {s['n_points']} vertices, "
        f"every method on the same frames. Weight iterations per frame: mean "
        f"{s['weight_iterations']['mean']:.1f}, median {s['weight_iterations']['median']:.0f}, "
        f"max {s['weight_iterations']['max']} (the same in every method with the plain loop).",
        "",
        "Frames/s and the ratio are of each method's best run; the median column compares the "
        f"median runs ({next(iter(s['methods'].values())).get('runs', '?')} calls of each fast method, "
        f"{s['methods']['per-frame loop (numpy SVD)'].get('runs', '?')} of the loops) and shows how much "
        "the shared machine moved the figures.",
        "",
        "| method | frames/s | × per-frame loop | × per-frame loop, median runs | peak memory (MB) |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, row in s["methods"].items():
        memory_text = (
            f"{row['peak_memory_mb']:.0f} ({row['peak_memory_frames']} frames)"
            if "peak_memory_mb" in row
            else ""
        )
        lines.append(
            f"| {name} | {row['frames_per_s']:.0f} | "
            f"{row['speed_up_over_per_frame_loop']:.1f} | {row.get('median_speed_up', float('nan')):.1f} "
            f"| {memory_text} |"
        )
    lines += ["", speed_verdict(s["methods"]), ""]
    for label, key in [
        (f"wcme.estimate ({s['default_backend']} backend, the default)", "difference_to_loop"),
        ("the numpy backend", "numpy_backend_difference_to_loop"),
    ]:
        d = s[key]
        lines.append(
            f"Largest difference of {label} to the per-frame loop: rotation {d['rotation']:.1e}, "
            f"translation {d['translation_m']:.1e} m; rigid sets differ in "
            f"{d['rigid_sets_differ_in_frames']} frames, iteration counts in "
            f"{d['iterations_differ_in_frames']}."
        )
    if "screen" in s:
        fast_name = next(iter(s["methods"]))
        fast_s = s["methods"][fast_name]["seconds"]
        loop_s = s["methods"]["per-frame loop (numpy SVD)"]["seconds"]
        screen_s = s["screen"]["seconds"]
        lines += [
            "",
            f"The frame screen that every estimator runs before any fit (wild samples, scale, "
            f"degenerate frames; `wcme.screen.FrameScreen`) alone ran at "
            f"{s['screen']['frames_per_s']:.0f} frames/s in this run (one thread): "
            f"{screen_s:.2f} s of the {fast_s:.2f} s of {fast_name} and of the {loop_s:.2f} s "
            f"of the per-frame loop. Without it, the weight loops would compare as "
            f"{(loop_s - screen_s) / max(fast_s - screen_s, 1e-9):.0f}× (a difference of "
            "times measured separately, so only a rough figure).",
        ]
    a = s.get("anderson")
    if a:
        d = a["difference_to_loop"]
        lines += [
            "",
            f'With `acceleration="anderson"` (numba backend, default depth): weighted fits per frame '
            f"mean {a['iterations']['mean']:.2f}, median {a['iterations']['median']:.0f}, max "
            f"{a['iterations']['max']} ({a['fewer_iterations']:.2f} times fewer than the plain "
            f"loop). Against the per-frame loop at the default tolerance: rigid sets differ in "
            f"{d['rigid_sets_differ_in_frames']} frames, rotations by up to "
            f"{d['rotation_deg']:.1e} degrees (translation {d['translation_m']:.1e} m), which is "
            "what the tolerance leaves open: each loop stops about that far from the exact fixed point.",
            "",
            "At finer tolerances (first "
            f"{a['tolerances'][0]['frames']} frames; 'exact' is the plain loop at tol=1e-14):",
            "",
            "| tol | plain fits / frame | plain to exact (°) | "
            + " | ".join(
                f"depth {k}: × fewer fits | depth {k}: sets differ | depth {k}: to plain (°) "
                f"| depth {k}: to exact (°)"
                for k in SWEEP_DEPTHS
            )
            + " |",
            "| ---: " * (3 + 4 * len(SWEEP_DEPTHS)) + "|",
        ]
        for row in a["tolerances"]:
            cells = [
                f"{row['tol']:g}",
                f"{row['plain_fits_per_frame']:.2f}",
                f"{row['plain_to_exact_deg']:.1e}",
            ]
            for k in SWEEP_DEPTHS:
                r = row[f"depth_{k}"]
                cells += [
                    f"{r['fewer_fits']:.2f}",
                    str(r["rigid_sets_differ_in_frames"]),
                    f"{r['rotation_to_plain_deg']:.1e}",
                    f"{r['to_exact_deg']:.1e}",
                ]
            lines.append("| " + " | ".join(cells) + " |")
        lines += ["", acceleration_verdict(a["tolerances"], a["fewer_iterations"], d["rotation_deg"])]
    lines += [
        "",
        f"The first call in this process (50 frames) took {s['first_call_s']:.2f} s: it loads the "
        "compiled kernel from numba's on-disk cache (compiling it, the first time ever, takes "
        "a few seconds more).",
        "",
        "## Memory on long captures (one worker)",
        "",
        "Peak extra memory is the traced peak (tracemalloc, numpy included) minus the arrays",
        "returned; the input is not copied. tracemalloc does not see what numba's compiled",
        "kernel allocates itself: a few arrays of N values per call, freed when it returns.",
        "",
        "| backend | frames | chunk_size | peak extra memory (MB) | returned arrays (MB) | input (MB) "
        "| seconds |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in results["memory"]["runs"]:
        lines.append(
            f"| {row.get('backend', 'numpy')} | {row['frames']} | {row['chunk_size']} | "
            f"{row['peak_extra_mb']:.1f} | "
            f"{row['output_mb']:.0f} | {row['input_mb']:.0f} | {row['seconds']:.0f} |"
        )
    lines += [
        "",
        "Chunked results identical to unchunked (chunk sizes 1, 37, 256 against 1000 "
        f"frames at once): {results['chunking_identical']}.",
        "",
    ]
    if "sequence" in results:
        lines += [sequence_markdown(results["sequence"])]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--long-frames", type=int, default=120_000)
    parser.add_argument("--short-frames", type=int, default=12_000)
    parser.add_argument("--chunk-sizes", type=int, nargs="+", default=[256, 32, 1024])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--quick", action="store_true", help="300 frames, captures of 2,000 and 10,000 frames; writes nothing"
    )
    parser.add_argument(
        "--sequence-only",
        action="store_true",
        help="only time wcme.estimate_sequence against wcme.estimate; writes nothing unless --write",
    )
    parser.add_argument(
        "--write",
        action="store_true",
        help="with --sequence-only: replace the estimate_sequence section of results.json and "
        "results.md (the other sections are kept as they were measured)",
    )
    args = parser.parse_args(argv)
    if args.write and not args.sequence_only:
        parser.error("--write goes with --sequence-only (a full run always writes its results)")
    if args.sequence_only:
        timing = sequence_timing(args.frames, args.repeats, args.seed)
        print(sequence_markdown(timing))
        if args.write:
            path = HERE / "results.json"
            if not path.exists():
                parser.error(f"{HERE.name}/results.json does not exist: run the full benchmark first")
            results = json.loads(path.read_text())
            results["sequence"] = timing
            path.write_text(json.dumps(results, indent=2) + "\n")
            (HERE / "results.md").write_text(markdown(results))
            print(f"replaced the estimate_sequence section of {HERE.name}/results.json and results.md")
        return 0
    if args.quick:
        args.frames, args.short_frames, args.long_frames = 300, 2000, 10_000
    results = dict(machine=machine())
    print("machine:", json.dumps(results["machine"]), flush=True)
    print("speed:", flush=True)
    results["speed"] = speed(args.frames, args.repeats, args.seed)
    for name, row in results["speed"]["methods"].items():
        print(
            f"{name:45s} {row['frames_per_s']:8.0f} frames/s  "
            f"{row['speed_up_over_per_frame_loop']:5.1f} x the per-frame loop",
            flush=True,
        )
    print("difference to the loop:", results["speed"]["difference_to_loop"], flush=True)
    print("memory:", flush=True)
    results["memory"] = memory(args.long_frames, args.short_frames, args.chunk_sizes, args.seed)
    results["chunking_identical"] = chunking_identical(args.seed)
    print("chunked == unchunked:", results["chunking_identical"], flush=True)
    print("estimate_sequence:", flush=True)
    results["sequence"] = sequence_timing(args.frames, args.repeats, args.seed)
    if not args.quick:
        (HERE / "results.json").write_text(json.dumps(results, indent=2) + "\n")
        (HERE / "results.md").write_text(markdown(results))
        print(f"wrote {HERE.name}/results.json and {HERE.name}/results.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
