"""Batches of captures: a failed capture is reported and the others still run, serially, in
local processes (``--jobs``) or on a Dask cluster (``--scheduler``), with the same outputs."""

from __future__ import annotations

import logging
import zipfile

import numpy as np
import pytest

import wcme
from wcme import capture as cap
from wcme import cli, stabilization

GOOD = ("a_good.csv", "e_good.trc", "f_good.c3d")
BROKEN = ("b_member.npz", "c_crc.npz", "d_random.c3d")


@pytest.fixture
def session(tmp_path, rng):
    """A folder of captures, some broken: an .npz whose member is not .npy, an .npz with a bad
    CRC and a .c3d of random bytes, between good ones (so good ones come after broken ones)."""
    reference = rng.uniform(-0.08, 0.08, (12, 3))
    frames = reference + rng.normal(scale=1e-4, size=(30, 12, 3))
    frames[10:, :3] += 0.01  # three markers deform, so the weights matter
    capture = wcme.Capture(
        points=frames, marker_names=[f"m{i}" for i in range(12)], frame_rate=50.0, source="take"
    )
    folder = tmp_path / "session"
    folder.mkdir()
    cap.write_csv(folder / "a_good.csv", capture)
    with zipfile.ZipFile(folder / "b_member.npz", "w") as archive:
        archive.writestr("notes.txt", "not an array")
    np.savez(folder / "c_crc.npz", points=frames)
    damaged = bytearray((folder / "c_crc.npz").read_bytes())
    damaged[200] ^= 0xFF  # inside the member's data: its CRC no longer matches
    (folder / "c_crc.npz").write_bytes(bytes(damaged))
    (folder / "d_random.c3d").write_bytes(rng.bytes(5000))
    cap.write_trc(folder / "e_good.trc", capture)
    cap.write_c3d(folder / "f_good.c3d", capture)
    return folder


def batch(folder, out, *extra):
    """The argv of a batch over the session's captures (.npz files need a rate and a unit)."""
    files = [folder / name for name in sorted(GOOD + BROKEN)]
    return ["stabilize", *files, "-o", out, "--frame-rate", "50", "--units", "m", "-q", *extra]


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    return code, capsys.readouterr().err


def table_rows(err):
    """The summary table's rows by capture name."""
    lines = err.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("capture  "))
    return {line.split()[0]: line for line in lines[start + 1 :]}


def outputs(folder):
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir())}


def test_a_batch_reports_every_failed_capture_and_runs_the_rest(session, tmp_path, capsys):
    code, err = run(batch(session, tmp_path / "out"), capsys)
    assert code == 1  # some captures failed
    rows = table_rows(err)
    assert sorted(rows) == sorted(GOOD + BROKEN)
    for name in GOOD:
        assert rows[name].endswith("done"), rows[name]
        stem = name.split(".")[0]
        for suffix in stabilization.OUTPUT_SUFFIXES.values():
            assert (tmp_path / "out" / (stem + suffix)).is_file()
    for name in BROKEN:
        reason = rows[name].split("FAILED: ", 1)[1]
        assert name in reason and len(reason) > len(name) + 5, rows[name]
        assert not list((tmp_path / "out").glob(name.split(".")[0] + "*"))
    assert "Traceback" not in err


def test_an_unexpected_exception_is_that_captures_failure(session, tmp_path, capsys, monkeypatch):
    """A defect of the program met on one capture (here a planted RuntimeError) is reported
    with its kind, and the batch goes on; an interrupt still stops it."""
    open_source = cli.open_source

    def failing(spec, **options):
        if "e_good" in str(spec):
            raise RuntimeError("planted")
        return open_source(spec, **options)

    monkeypatch.setattr(cli, "open_source", failing)
    code, err = run(batch(session, tmp_path / "out"), capsys)
    rows = table_rows(err)
    assert code == 1
    assert "FAILED: " in rows["e_good.trc"] and "unexpected RuntimeError: planted" in rows["e_good.trc"]
    assert rows["f_good.c3d"].endswith("done")  # the capture after it ran
    assert (tmp_path / "out" / "f_good.npz").is_file()

    def interrupted(spec, **options):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "open_source", interrupted)
    code, err = run(batch(session, tmp_path / "again"), capsys)
    assert code == 130 and "interrupted" in err  # the batch stops: no table, no later capture
    assert "capture  " not in err
    assert not (tmp_path / "again").exists() or not any((tmp_path / "again").iterdir())


def test_a_batch_of_good_captures_exits_0(session, tmp_path, capsys):
    files = [session / name for name in GOOD]
    code, err = run(["stabilize", *files, "-o", tmp_path / "out", "-q"], capsys)
    assert code == 0, err
    assert all(row.endswith("done") for row in table_rows(err).values())


def test_the_same_inputs_give_the_same_archive_bytes(session, tmp_path, capsys):
    """OUT.npz holds no time of writing, so a rerun (or another process) writes the same bytes."""
    files = [session / "a_good.csv"]
    code, err = run(["stabilize", *files, "-o", tmp_path / "one", "-q"], capsys)
    assert code == 0, err
    first = (tmp_path / "one.npz").read_bytes()
    with zipfile.ZipFile(tmp_path / "one.npz") as archive:
        assert {member.date_time for member in archive.infolist()} == {stabilization.NPZ_MEMBER_DATE}
    (tmp_path / "one.npz").unlink()
    code, err = run(["stabilize", *files, "-o", tmp_path / "one", "-q", "--force"], capsys)
    assert code == 0, err
    assert (tmp_path / "one.npz").read_bytes() == first


def test_jobs_give_the_serial_outputs_messages_and_table(session, tmp_path, capsys):
    code, serial = run(batch(session, tmp_path / "serial"), capsys)
    code_jobs, parallel = run(batch(session, tmp_path / "jobs", "--jobs", "2"), capsys)
    assert (code, serial) == (code_jobs, parallel)
    assert outputs(tmp_path / "jobs") == outputs(tmp_path / "serial")
    assert len(outputs(tmp_path / "serial")) == 4 * len(GOOD)


def test_jobs_must_be_positive(session, tmp_path, capsys):
    code, err = run(batch(session, tmp_path / "out", "--jobs", "0"), capsys)
    assert code == 1 and "--jobs 0 must be at least 1" in err
    assert not (tmp_path / "out").exists()


def test_jobs_and_scheduler_exclude_each_other(session, tmp_path, capsys):
    code, err = run(batch(session, tmp_path / "out", "--jobs", "2", "--scheduler", "tcp://x:1"), capsys)
    assert code == 2 and "not allowed with argument" in err


def test_a_dask_cluster_gives_the_serial_outputs_and_reports_the_broken_capture(session, tmp_path, capsys):
    """Two worker processes on 127.0.0.1 (no dashboard), one task per capture."""
    distributed = pytest.importorskip(
        "distributed", reason="the cluster test needs Dask distributed: pip install -r environment.txt"
    )
    code, serial = run(batch(session, tmp_path / "serial"), capsys)
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    try:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        code_cluster, err = run(batch(session, tmp_path / "cluster", "--scheduler", address), capsys)
    finally:
        cluster.close()
    assert code_cluster == code == 1
    assert err == serial
    rows = table_rows(err)
    assert all("FAILED: " in rows[name] for name in BROKEN)
    assert all(rows[name].endswith("done") for name in GOOD)
    assert outputs(tmp_path / "cluster") == outputs(tmp_path / "serial")


def test_an_unreachable_scheduler_is_a_one_line_error(session, tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed", reason="needs Dask distributed: pip install -r environment.txt")
    monkeypatch.setattr(cli, "CLUSTER_CONNECT_SECONDS", 1)
    code, err = run(batch(session, tmp_path / "out", "--scheduler", "tcp://127.0.0.1:9"), capsys)
    assert code == 1 and "--scheduler tcp://127.0.0.1:9: no Dask scheduler answered" in err
    assert not (tmp_path / "out").exists()
