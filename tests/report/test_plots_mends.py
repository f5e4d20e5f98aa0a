"""Figure defects a user found (issue 31): the extension hook in learning curves, the small-n labels
on the boxes, the shared legend over the title."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.patches import Rectangle

from bench.report import plots as P
from bench.report import stats as S


def _renderer(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _curve(steps, algo="ppo"):
    return pd.DataFrame(dict(env="Hopper-v5", algo=algo, timesteps=steps, estimate=np.arange(len(steps)) * 10.0,
                             lower=np.arange(len(steps)) * 10.0 - 1, upper=np.arange(len(steps)) * 10.0 + 1,
                             n_seeds=5, stat="iqm", reps=10))


def test_an_extensions_first_evaluation_is_not_drawn_as_a_hook():
    """A run of 1 M steps extended with --resume is evaluated at 1 000 000 and 1 003 520: the second point
    is not drawn (it made a near-vertical hook); everything else is, line and band alike."""
    steps = [0, 250_000, 500_000, 750_000, 1_000_000, 1_003_520, 1_253_520, 1_503_520]
    fig = P.plot_learning_curve(_curve(steps))
    (line,) = fig.axes[0].get_lines()
    kept = [0, 250_000, 500_000, 750_000, 1_000_000, 1_253_520, 1_503_520]
    np.testing.assert_array_equal(line.get_xdata(), kept)
    np.testing.assert_array_equal(line.get_ydata(), [0.0, 10, 20, 30, 40, 60, 70])
    band_x = fig.axes[0].collections[0].get_paths()[0].vertices[:, 0]
    assert 1_003_520 not in band_x and 1_253_520 in band_x

    # at the end of a curve the final evaluation is kept and the one just before it goes
    end = P.drop_close_evaluations(_curve([0, 250_000, 500_000, 1_000_000, 1_003_520]))
    assert list(end["timesteps"]) == [0, 250_000, 500_000, 1_003_520]
    # evenly spaced evaluations (and short curves) are drawn as they are
    assert list(P.drop_close_evaluations(_curve([0, 10, 20, 30]))["timesteps"]) == [0, 10, 20, 30]
    assert list(P.drop_close_evaluations(_curve([0, 1]))["timesteps"]) == [0, 1]


def _boxes_and_labels(fig, renderer):
    for ax in fig.axes:
        boxes = [p.get_window_extent(renderer) for p in ax.patches if isinstance(p, Rectangle) and p.get_height() > 0]
        dots = [ln.get_window_extent(renderer) for ln in ax.get_lines() if ln.get_marker() == "o"]
        labels = [t for t in ax.texts if "< 5" in t.get_text()]
        yield ax, boxes, dots, labels


@pytest.mark.parametrize("kind", ["aggregate", "poi"])
def test_small_n_labels_sit_beside_the_boxes_not_on_them(kind):
    """The red "n=3 < 5" labels were drawn at the right end of each row, on top of any box reaching it."""
    rng = np.random.default_rng(0)
    scores = {"PPO": rng.random((3, 2)) + 0.6, "SAC": rng.random((3, 2)), "TD3": rng.random((3, 2)) * 0.5}
    if kind == "aggregate":
        fig = P.plot_aggregate_metrics(S.aggregate_metrics(scores, reps=50), points=scores)
    else:
        fig = P.plot_probability_of_improvement(S.probability_of_improvement(scores, reps=50))
    renderer = _renderer(fig)
    n_labels = 0
    for ax, boxes, dots, labels in _boxes_and_labels(fig, renderer):
        assert boxes
        frame = ax.get_window_extent(renderer)
        for t in labels:
            box = t.get_window_extent(renderer)
            assert not any(box.overlaps(b) for b in boxes), (kind, t.get_text())
            assert not any(box.overlaps(d) for d in dots if kind == "poi")  # poi: the estimate's dot
            assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
        n_labels += len(labels)
    assert n_labels == (4 * 3 if kind == "aggregate" else 3)  # every small-n interval still says so


@pytest.mark.parametrize("n_envs", [1, 3])
def test_the_shared_legend_of_the_learning_curves_covers_no_title(n_envs):
    rows = pd.concat([_curve([0, 10, 20], algo=a).assign(env=f"Env{e}-v0", n_seeds=2)
                      for a in ("a2c", "ppo", "sac", "td3", "trpo", "vpg") for e in range(n_envs)])
    fig = P.plot_learning_curves(rows)
    renderer = _renderer(fig)
    (legend,) = fig.legends
    leg = legend.get_window_extent(renderer)
    titles = [fig._suptitle.get_window_extent(renderer)] + [ax.title.get_window_extent(renderer)
                                                             for ax in fig.axes if ax.get_visible()]
    assert not any(leg.overlaps(t) for t in titles)
    assert all(leg.x0 >= ax.get_window_extent(renderer).x1 for ax in fig.axes if ax.get_visible())
