"""Rules of stabilizing one capture with the ``wcme stabilize`` command that users rely on: the
progress bar of a long capture, the refusal of an oversized ``--sequence`` and the predefined fit
with ``--sequence``.

Each test names the rule it pins; it fails when the rule is changed.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from wcme import capture as cap
from wcme import cli, stabilization


def parse(source, out, *extra):
    return cli.build_parser().parse_args(["stabilize", str(source), "-o", str(out), *extra])


# ------------------------------------------------------------------------------- progress bar


def test_the_progress_bar_is_named_after_the_capture_and_leaves_no_line_behind(
    small_capture, tmp_path, capsys
):
    """The bar of a capture longer than a chunk goes to stderr (stdout stays for the summary),
    starts with the capture's name, and is wiped when the capture is done: no line of it stays
    above the summary."""
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    cli.stabilize_one(
        source, tmp_path / "o", parse(source, tmp_path / "o", "--chunk-frames", "3", "--formats", "npz")
    )
    captured = capsys.readouterr()
    assert captured.out == ""
    assert re.search(r"(^|\r)take\.csv:\s+\d+%\|", captured.err), captured.err
    assert "\n" not in captured.err and captured.err.endswith("\r"), repr(captured.err)
    assert captured.err.rstrip("\r").rsplit("\r", 1)[-1].strip() == ""  # the last thing drawn is blank


def test_in_a_batch_each_capture_s_bar_is_drawn_on_its_own_line(small_capture, tmp_path, capsys):
    """A capture given bar position 2 (the third running at once) draws its bar two lines below the
    cursor and moves back up, so the bars of captures run side by side do not overwrite each other."""
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    parsed = parse(source, tmp_path / "o", "--chunk-frames", "3", "--formats", "npz")
    cli.stabilize_one(source, tmp_path / "o", parsed, progress_position=2)
    err = capsys.readouterr().err
    assert re.search(r"\n\n\rtake\.csv:\s+\d+%\|[^\n]*\x1b\[A\x1b\[A", err), repr(err)


def test_the_progress_bar_redraws_twice_a_second(small_capture, tmp_path, capsys, monkeypatch):
    """The bar is redrawn every half second of the run, not on every chunk: with a chunk every
    0.3 s (on the bar's clock), every second chunk, so a stderr kept in a log does not get a line
    per chunk, and the bar still moves while the capture runs."""
    import time

    import tqdm.std

    clock = [time.time()]  # near the real time, so tqdm's monitor thread sees no stalled bar
    monkeypatch.setattr(tqdm.std, "time", lambda: clock[0])
    estimate = cli.estimate_chunk

    def a_chunk_takes_0_3_seconds(*args, **keywords):
        clock[0] += 0.3
        return estimate(*args, **keywords)

    monkeypatch.setattr(cli, "estimate_chunk", a_chunk_takes_0_3_seconds)
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    parsed = parse(source, tmp_path / "o", "--chunk-frames", "1", "--formats", "npz")
    cli.stabilize_one(source, tmp_path / "o", parsed)
    shown = [int(n) for n in re.findall(r"take\.csv:\s+\d+%\|[^|]*\| (\d+)/10", capsys.readouterr().err)]
    assert shown == [0, 2, 4, 6, 8, 10]


# ------------------------------------------------------------------------------------ writing


def test_the_outputs_are_written_on_a_thread_named_wcme_writer_in_chunk_order(
    small_capture, tmp_path, monkeypatch
):
    """Each chunk's outputs are written off the main thread (which reads and estimates the next
    chunk meanwhile), on a thread a stack dump or profiler shows as wcme-writer, chunk after chunk
    in frame order."""
    import threading

    seen = []
    write = cli.OutputSet.write

    def spy(self, start, points, *rest):
        seen.append((threading.current_thread().name, start, len(points)))
        return write(self, start, points, *rest)

    monkeypatch.setattr(cli.OutputSet, "write", spy)
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    cli.stabilize_one(source, tmp_path / "o", parse(source, tmp_path / "o", "-q", "--chunk-frames", "4"))
    assert [(start, size) for _, start, size in seen] == [(0, 4), (4, 4), (8, 2)]
    assert all(name.startswith("wcme-writer") for name, _, _ in seen), seen


# -------------------------------------------------------------------------------- --sequence


def test_an_oversized_sequence_is_refused_naming_the_capture(small_capture, tmp_path, monkeypatch):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    monkeypatch.setattr(stabilization, "SEQUENCE_MAX_SAMPLES", 119)  # 10 frames x 12 markers is 120
    with pytest.raises(ValueError, match=r"^take\.csv: --sequence holds the whole capture in memory"):
        cli.stabilize_one(source, tmp_path / "big", parse(source, tmp_path / "big", "-q", "--sequence"))
    assert not list(tmp_path.glob("big*"))


def test_predefined_markers_are_the_only_points_the_fit_uses_with_sequence_too(small_capture, tmp_path):
    """--predefined with --sequence fits every frame on those markers alone, as without --sequence
    (a least-squares fit on fixed markers has nothing to share between frames): the same poses."""
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    chosen = "m0,m1,m2,m7"  # m0-m2 deform from frame 5 on: WCME would leave them out
    for name, extra in (("s", ["--sequence"]), ("f", [])):
        parsed = parse(source, tmp_path / name, "-q", "--formats", "npz", "--predefined", chosen, *extra)
        outcome = cli.stabilize_one(source, tmp_path / name, parsed)
        assert outcome.used == (4, 4, 4)
    sequence, frames = np.load(tmp_path / "s.npz"), np.load(tmp_path / "f.npz")
    assert (sequence["rigid_mask"] == np.isin(np.arange(12), [0, 1, 2, 7])).all()
    np.testing.assert_allclose(sequence["pose_rotation"], frames["pose_rotation"], atol=1e-12)
    np.testing.assert_allclose(sequence["pose_translation"], frames["pose_translation"], atol=1e-12)
