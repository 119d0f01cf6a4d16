"""The step-by-step notebook's outcome table and its last-iteration picture."""

from __future__ import annotations

import numpy as np

from wcme import stepwise, synthetic
from wcme.studies import step_study


def test_outcome_table_has_a_row_per_run(rng):
    sequence = synthetic.make_sequence(rng, n_frames=12)
    frame = 8
    runs = {
        (p, 1.0): (sequence, stepwise.frame_history(sequence.reference, sequence.frames[frame], power=p))
        for p in (1, 2)
    }
    table = step_study.outcome_table(runs, sequence.rigid_mask, frame)
    assert list(table["p"]) == [1, 2] and list(table["noise [mm]"]) == [1.0, 1.0]
    for (p, _), (_, run) in runs.items():
        row = table[table["p"] == p].iloc[0]
        assert row["iterations"] == run.n_iterations and row["rigid set"] == run.n_rigid[-1]
        assert row["rotation error [deg]"] == run.rotation_error_deg(sequence.rotation[frame])[-1]
        assert 0 < row["truly rigid share"] <= 1


def test_last_iteration_png_is_a_picture(rng):
    sequence = synthetic.make_sequence(rng, n_frames=4)
    run = stepwise.frame_history(sequence.reference, sequence.frames[2], power=2)
    png = step_study.last_iteration_png(sequence, run, sequence.mesh.vertices, sequence.rigid_mask, 2, dpi=20)
    assert png.startswith(b"\x89PNG") and len(png) > 1000
    assert np.any(sequence.rigid_mask)
