"""One frame of WCME, iteration by iteration (wcme.stepwise), and the book's playable outputs."""

from __future__ import annotations

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import wcme  # noqa: E402
from wcme import plotting, stepwise, synthetic  # noqa: E402


@pytest.fixture(scope="module")
def peak_frame():
    sequence = synthetic.make_sequence(np.random.default_rng(3), n_frames=80)
    frame = int(np.argmax(sequence.amplitude))
    return sequence, frame


@pytest.fixture(scope="module")
def history(peak_frame):
    sequence, frame = peak_frame
    return stepwise.frame_history(sequence.reference, sequence.frames[frame])


def test_weight_of_ratio_is_the_estimators_rule(rng):
    residuals = rng.gamma(2.0, 1e-3, size=(3, 200))
    rigid = rng.random((3, 200)) < 0.8
    for power in (1.0, 2.0, 8.0):
        weights, new_rigid = wcme.wcme_weights(residuals, rigid, power=power)
        mean = np.array([row[mask].mean() for row, mask in zip(residuals, rigid)])
        expected = np.where(rigid, stepwise.weight_of_ratio(residuals / mean[:, None], power), 0.0)
        np.testing.assert_allclose(weights, expected, rtol=1e-12, atol=1e-15)
        assert np.array_equal(new_rigid, rigid & (residuals < stepwise.CUT_RATIO * mean[:, None]))


def test_weight_of_ratio_landmarks():
    assert stepwise.weight_of_ratio(1.0, 2) == pytest.approx(0.5)
    assert stepwise.weight_of_ratio(0.0, 8) == 1.0
    assert stepwise.CUT_RATIO == pytest.approx(2.0)
    assert stepwise.weight_of_ratio([1.999, 2.0, 3.0], 1)[1:].tolist() == [0.0, 0.0]
    with pytest.raises(ValueError, match="power"):
        stepwise.weight_of_ratio(1.0, 0)
    with pytest.raises(ValueError, match="ratio"):
        stepwise.weight_of_ratio(-1.0)


def test_history_ends_where_the_estimator_ends(peak_frame, history):
    sequence, frame = peak_frame
    final = wcme.estimate(sequence.reference, sequence.frames[frame])
    assert history.converged and history.n_iterations == int(final.iterations[0])
    np.testing.assert_array_equal(history.rigid[-1], final.rigid[0])
    np.testing.assert_allclose(history.rotation[-1], final.rotation[0], atol=1e-12)
    np.testing.assert_allclose(history.weights[-1], final.weights[0], atol=1e-12)


def test_history_rows_follow_the_weight_rule(history):
    assert history.rigid[0].all() and (history.weights[0] == 1).all()
    assert np.isnan(history.mean_residual[0])
    for k in range(1, history.n_iterations + 1):
        weights, rigid = wcme.wcme_weights(history.residuals[k - 1][None], history.rigid[k - 1][None])
        np.testing.assert_allclose(history.weights[k], weights[0], atol=1e-12)
        np.testing.assert_array_equal(history.rigid[k], rigid[0])
        assert history.mean_residual[k] == pytest.approx(
            history.residuals[k - 1][history.rigid[k - 1]].mean()
        )
    assert (np.diff(history.n_rigid) <= 0).all(), "the rigid set can only shrink"


def test_history_shows_the_rigid_set_closing_in(peak_frame, history):
    sequence, frame = peak_frame
    error = history.rotation_error_deg(sequence.rotation[frame])
    purity, kept = history.rigid_shares(sequence.rigid_mask)
    assert error[-1] < error[0] / 3, "WCME should improve on least squares at the peak of deformation"
    assert purity[-1] > purity[0] and kept[-1] > 0.9
    shown = stepwise.settling_iterations(history)
    assert shown[0] == 0 and shown[-1] == history.n_iterations and shown == sorted(set(shown))


def test_history_refuses_what_it_cannot_record(peak_frame):
    sequence, frame = peak_frame
    with pytest.raises(ValueError, match="acceleration"):
        stepwise.frame_history(sequence.reference, sequence.frames[frame], acceleration="anderson")
    with pytest.raises(ValueError, match="one"):
        stepwise.frame_history(sequence.reference, sequence.frames[:2])


def test_capped_history_is_not_converged(peak_frame):
    sequence, frame = peak_frame
    capped = stepwise.frame_history(sequence.reference, sequence.frames[frame], max_iterations=3)
    assert capped.n_iterations == 3 and not capped.converged


def test_animation_html_is_offline_and_stable(peak_frame, history):
    sequence, frame = peak_frame
    texts = []
    for _ in range(2):
        animation = stepwise.iteration_animation(
            history, sequence.mesh.vertices, sequence.rigid_mask, sequence.rotation[frame], iterations=[0, 1]
        )
        texts.append(plotting.animation_html(animation, dpi=30))
    assert texts[0] == texts[1], "the same animation should give the same HTML"
    assert not re.search(r"https?://", texts[0]) and "font-awesome" not in texts[0]
    assert 'type="range"' in texts[0] and texts[0].count("data:image/png;base64") >= 2


def test_image_slider_has_one_slider_per_control():
    def picture(value):
        fig, ax = plt.subplots(figsize=(1, 1))
        ax.plot([0, value])
        ax.set_ylim(0, 30)
        return plotting.png_bytes(fig, dpi=20)

    images = {(p, s): picture(10 * p + s) for p in (1, 2) for s in (0.5, 1.0, 2.0)}
    text = plotting.image_slider(images, [("p", (1, 2)), ("noise", (0.5, 1.0, 2.0))])
    assert text.count('type="range"') == 2 and 'max="2"' in text
    assert len(set(re.findall(r'"(data:image/png;base64,[^"]+)"', text))) == 6
    with pytest.raises(ValueError, match="one image per combination"):
        plotting.image_slider(dict(list(images.items())[:5]), [("p", (1, 2)), ("noise", (0.5, 1.0, 2.0))])
