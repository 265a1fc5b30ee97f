"""tpgmm.plot draws what it says (checked on the artists) and writes figures headless."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.patches import Ellipse, Rectangle

import tpgmm
import tpgmm.plot as tplot

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def lines(ax):
    return [line.get_xydata() for line in ax.get_lines()]


def test_new_axes_are_on_the_agg_canvas_and_pyplot_is_not_used():
    fig, ax = tplot.subplots()
    assert isinstance(fig.canvas, FigureCanvasAgg) and ax.figure is fig
    code = "import tpgmm.plot, sys; tpgmm.plot.plot_errors({'a': 1.0}); " \
           "print('matplotlib.pyplot' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_plot_frame_draws_origin_and_the_columns_of_A():
    A = np.array([[0.0, -2.0], [1.0, 0.0]])
    b = np.array([0.5, -1.0])
    ax = tplot.plot_frame(tpgmm.Frame(A, b), scale=0.5)
    origin, axis0, axis1 = lines(ax)
    np.testing.assert_array_equal(origin, [b])
    np.testing.assert_allclose(axis0, [b, b + 0.5 * A[:, 0]])
    np.testing.assert_allclose(axis1, [b, b + 0.5 * A[:, 1]])
    # An (A, b) pair draws the same.
    assert [x.tolist() for x in lines(tplot.plot_frame((A, b), scale=0.5))] == \
        [x.tolist() for x in lines(ax)]


def test_plot_demonstrations_draws_each_trajectory_and_its_frames(tmp_path, demos):
    ax = tplot.plot_demonstrations(demos, frame_scale=0.2)
    drawn = lines(ax)
    # Per demo: the trajectory, its start dot, then per frame the origin and two axes.
    per_demo = 2 + 3 * demos[0].P
    assert len(drawn) == per_demo * len(demos)
    for n, d in enumerate(demos):
        block = drawn[n * per_demo:(n + 1) * per_demo]
        np.testing.assert_array_equal(block[0], d.y)
        for j, f in enumerate(d.frames):
            origin, axis0, axis1 = block[2 + 3 * j: 5 + 3 * j]
            np.testing.assert_array_equal(origin, [f.b])
            np.testing.assert_allclose(axis0[1], f.b + 0.2 * f.A[:, 0])
            np.testing.assert_allclose(axis1[1], f.b + 0.2 * f.A[:, 1])
    assert ax.get_legend_handles_labels()[1] == [d.name for d in demos]
    path = tmp_path / "demos.png"
    ax.figure.savefig(path)
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_per_sample_frames_draw_the_path_of_their_origin(demos):
    d = demos[0]
    moving = [[tpgmm.Frame(f.A, f.b + 0.01 * k) for k in range(d.T)] for f in d.frames]
    ax = tplot.plot_frames(moving, scale=0.1)
    drawn = lines(ax)
    assert len(drawn) == d.P * 4  # the dotted path, then the frame at its first sample
    np.testing.assert_allclose(drawn[0], [f.b for f in moving[0]])
    np.testing.assert_array_equal(drawn[1], [moving[0][0].b])
    # Stacked arrays are the same frames.
    stacked = [(np.array([f.A for f in track]), np.array([f.b for f in track]))
               for track in moving]
    assert [x.tolist() for x in lines(tplot.plot_frames(stacked, scale=0.1))] == \
        [x.tolist() for x in drawn]


def test_covariance_ellipse_axes_are_the_eigenvectors():
    e = tplot.covariance_ellipse([1.0, 2.0], [[4.0, 0.0], [0.0, 1.0]], n_std=2.0)
    assert e.center == (1.0, 2.0)
    assert e.width == pytest.approx(8.0) and e.height == pytest.approx(4.0)
    assert e.angle % 180.0 == pytest.approx(0.0)
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    R = np.array([[c, -s], [s, c]])
    rotated = tplot.covariance_ellipse([0, 0], R @ np.diag([9.0, 1.0]) @ R.T)
    assert rotated.width == pytest.approx(6.0) and rotated.height == pytest.approx(2.0)
    assert rotated.angle % 180.0 == pytest.approx(30.0)
    with pytest.raises(ValueError, match="2 x 2"):
        tplot.covariance_ellipse([0, 0], np.eye(3))


def test_plot_reproduction_draws_the_mean_and_covariance_ellipses(demos, tmp_path):
    skill = tpgmm.fit(demos, K=3)
    d = demos[0]
    mean, sigma = tpgmm.reproduce(skill, d.frames, d.t)
    ax = tplot.plot_reproduction(mean, sigma, every=25, frames=d.frames, label="repro")
    ellipses = [p for p in ax.patches if isinstance(p, Ellipse)]
    samples = sorted(set(range(0, d.T, 25)) | {d.T - 1})
    assert len(ellipses) == len(samples)
    for e, k in zip(ellipses, samples):
        np.testing.assert_allclose(e.center, mean[k])
        values = np.linalg.eigvalsh(sigma[k])
        assert e.width == pytest.approx(2.0 * np.sqrt(values[1]), rel=1e-9)
        assert e.height == pytest.approx(2.0 * np.sqrt(values[0]), rel=1e-9)
    np.testing.assert_array_equal(lines(ax)[0], mean)
    assert len(lines(ax)) == 1 + 3 * d.P  # mean, then the frames
    path = tmp_path / "repro.png"
    ax.figure.savefig(path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    with pytest.raises(ValueError, match="sigma must be T x D x D"):
        tplot.plot_reproduction(mean, sigma[:-1])
    assert not tplot.plot_reproduction(mean).patches  # mean only


def test_plot_errors_one_series_and_grouped(demos):
    skill = tpgmm.fit(demos[:3], K=3)
    before = tpgmm.evaluate(skill, demos)
    after = tpgmm.evaluate(tpgmm.add_by_direct_update(skill, demos[3:]).skill, demos)
    ax = tplot.plot_errors(before)
    bars = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert [b.get_height() for b in bars] == [e.error for e in before]
    assert [t.get_text() for t in ax.get_xticklabels()] == [e.name for e in before]
    assert "eq. 17" in ax.get_ylabel()

    grouped = tplot.plot_errors({"before": before, "after": after})
    heights = [p.get_height() for p in grouped.patches if isinstance(p, Rectangle)]
    assert heights == [e.error for e in before] + [e.error for e in after]
    assert [t.get_text() for t in grouped.get_legend().get_texts()] == ["before", "after"]

    as_mapping = tplot.plot_errors({e.name: e.error for e in before})
    assert [p.get_height() for p in as_mapping.patches] == [e.error for e in before]
    with pytest.raises(ValueError, match="series 'b'"):
        tplot.plot_errors({"a": before, "b": before[:2]})


def test_spatial_plots_need_two_coordinates():
    with pytest.raises(ValueError, match="dims must be two different coordinates"):
        tplot.plot_reproduction(np.zeros((5, 1)))
    with pytest.raises(ValueError, match="dims must be two different coordinates"):
        tplot.plot_reproduction(np.zeros((5, 3)), dims=(1, 1))


def test_draw_frame_is_the_figure_scripts_frame_and_theirs_is_this_one():
    """draw_frame (what the tool's figures use): the origin, then one arrow per drawn axis from b
    to b + scale * A[:, k] in that axis's colour; frame_scale draws the longest column as 12 % of
    the extent. experiments/figure_common.py hands the scripts this very module's functions."""
    from pathlib import Path
    import importlib.util

    A = np.array([[0.0, -0.32], [0.32, 0.0]])
    b = np.array([1.0, 2.0])
    # 0.12 * 2.0 / 0.32 by hand; a JSON frame, a Frame and an (A, b) pair are the same frame.
    for frame in ({"A": A.tolist(), "b": b.tolist()}, tpgmm.Frame(A, b), (A, b)):
        assert tplot.frame_scale([frame], 2.0) == pytest.approx(0.75, rel=1e-15)
        fig, ax = tplot.subplots()
        tplot.draw_frame(ax, frame, 0.75, label="frame 1")
        assert [x.tolist() for x in lines(ax)] == [[[1.0, 2.0]]]
        arrows = [a for a in ax.texts if a.arrow_patch is not None]
        assert [tuple(a.xy) for a in arrows] == [pytest.approx((1.0, 2.24)),
                                                 pytest.approx((0.76, 2.0))]
        assert [a.arrow_patch.get_edgecolor()[:3] for a in arrows] == \
            [pytest.approx((0.839, 0.153, 0.157), abs=1e-3),
             pytest.approx((0.173, 0.627, 0.173), abs=1e-3)]  # #d62728, #2ca02c
    assert tplot.data_extent([np.array([[0.0, 0.0], [3.0, -1.0]])]) == 3.0
    assert tplot.data_extent([]) == 1.0
    assert [h.get_label() for h in tplot.frame_legend_handles(2)] == \
        ["frame axis 1 (column 1 of A)", "frame axis 2 (column 2 of A)"]

    repo = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("figure_common",
                                                  repo / "experiments" / "figure_common.py")
    fc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fc)
    assert Path(fc.tplot.__file__).resolve() == repo / "python" / "tpgmm" / "plot.py"
    assert fc.draw_frame.__code__.co_code == tplot.draw_frame.__code__.co_code
