"""The step-by-step notebook's helpers: the loop's last iteration as a picture, and its outcome table.

``wcme_step_by_step`` follows WCME's loop on one frame of the synthetic model
(:mod:`wcme.stepwise` records and draws the iterations); this module renders
one run's last iteration for the power/noise slider and tabulates every run.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from wcme import plotting, stepwise


def last_iteration_png(
    noisy, run, vertices: np.ndarray, truly_rigid: np.ndarray, frame: int, *, dpi: float = 64
) -> bytes:
    """The last iteration of ``run`` (a :func:`wcme.stepwise.frame_history`) on frame ``frame``, as PNG bytes.

    Parameters
    ----------
    noisy : synthetic sequence
        The sequence the run was made on (its ``rotation`` and ``noise`` are shown).
    run : stepwise history
        The loop's record on that frame.
    vertices : (N, 3) array, metres
        The model's vertices, for drawing.
    truly_rigid : (N,) bool array
        Which vertices are truly rigid.
    frame : int
        The frame the run was made on.
    dpi : float
        Resolution of the picture.
    """
    fig, axes = stepwise.iteration_figure()
    stepwise.draw_iteration(axes, run, run.n_iterations, vertices, truly_rigid, noisy.rotation[frame])
    fig.suptitle(f"p = {run.options['power']:g}, noise σ = {noisy.noise * 1e3:g} mm: the last iteration")
    return plotting.png_bytes(fig, dpi=dpi)


def outcome_table(runs: Mapping[tuple, tuple], truly_rigid: np.ndarray, frame: int) -> pd.DataFrame:
    """One row per ``(power, noise_mm): (sequence, run)`` entry: iterations, rigid set, its purity, error.

    The rigid set's size and truly-rigid share and the rotation error [deg] are those
    after the loop's last iteration on frame ``frame``.
    """
    return pd.DataFrame(
        [
            {
                "p": p,
                "noise [mm]": noise_mm,
                "iterations": run.n_iterations,
                "rigid set": run.n_rigid[-1],
                "truly rigid share": run.rigid_shares(truly_rigid)[0][-1],
                "rotation error [deg]": run.rotation_error_deg(noisy.rotation[frame])[-1],
            }
            for (p, noise_mm), (noisy, run) in runs.items()
        ]
    )
