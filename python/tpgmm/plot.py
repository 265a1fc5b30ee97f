"""Figures for TP-GMM skills with matplotlib: demonstrations and their frames, reproductions
with their covariance ellipses, per-demonstration eq. 17 errors.

Every function draws into a given matplotlib ``Axes`` (``ax=``) or, without one, into a new
figure on the Agg canvas (:func:`subplots`), and returns the axes. Nothing here touches pyplot's
global state or the user's backend, so it runs headless; save with ``ax.figure.savefig(path)``.

Spatial plots show two coordinates ``dims`` (default the first two) of D >= 2 dimensional data.

The figure scripts of ``tpgmm experiment`` and ``tpgmm plot`` (experiments/plot.py,
experiments/plot_skill.py) draw with this module too: frames as arrows coloured per axis
(:func:`draw_frame`, :func:`frame_legend_handles`), covariance ellipses, extents and frame
scales. They load this file by its path (experiments/figure_common.py), without the compiled
module, so it imports nothing of tpgmm: only numpy and matplotlib.
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse

__all__ = [
    "subplots",
    "plot_frame",
    "plot_frames",
    "plot_demonstrations",
    "plot_reproduction",
    "plot_errors",
    "covariance_ellipse",
    "draw_frame",
    "draw_rotation_axes",
    "frame_legend_handles",
    "frame_scale",
    "data_extent",
    "axis_color",
]

# Colour of frame axis k (column k of A) in draw_frame: x red, y green, z blue, as in most robotics
# viewers.
FRAME_AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")
# Fraction of the data's extent the longest axis of a frame takes in the figure scripts.
FRAME_FRACTION = 0.12


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, **kwargs):
    """A new figure on the Agg canvas and its axes: ``(fig, axes)`` as ``Figure.subplots``.

    ``figsize`` defaults to 5 x 4.5 inches per panel; other keywords go to ``Figure.subplots``.
    """
    if figsize is None:
        figsize = (5.0 * ncols, 4.5 * nrows)
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def _axes(ax):
    return subplots()[1] if ax is None else ax


def _colors():
    return matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]


def _check_dims(D: int, dims) -> tuple[int, int]:
    dims = tuple(int(d) for d in dims)
    if len(dims) != 2 or not all(0 <= d < D for d in dims) or dims[0] == dims[1]:
        raise ValueError(f"dims must be two different coordinates in [0, {D}), got {dims}")
    return dims


def _frame_arrays(frame):
    """(A, b) of a Frame, an (A, b) pair or a frame as the JSON files hold it ({"A", "b"}):
    A D x D and b D, or T x D x D and T x D for a frame given per sample."""
    if isinstance(frame, Mapping):
        return np.asarray(frame["A"], dtype=float), np.asarray(frame["b"], dtype=float)
    if hasattr(frame, "A") and hasattr(frame, "b"):
        return np.asarray(frame.A, dtype=float), np.asarray(frame.b, dtype=float)
    A, b = frame
    return np.asarray(A, dtype=float), np.asarray(b, dtype=float)


def _frame_samples(frame):
    """(A, b, origins) of one frame (as :func:`_frame_arrays` takes it): A and b of its first
    sample, and the path of its origin (T x D) when it is given per sample, else None."""
    A, b = _frame_arrays(frame)
    if A.ndim == 3:
        return A[0], b[0], b
    return A, b, None


def axis_color(k: int):
    """Colour of frame axis k (0-based) in :func:`draw_frame`: red, green, blue, then grey."""
    return FRAME_AXIS_COLORS[k] if k < len(FRAME_AXIS_COLORS) else "0.45"


def draw_frame(ax, frame, scale: float, *, three_d: bool = False, lw: float = 1.6,
               alpha: float = 1.0, label=None, origin_color="0.2", zorder: int = 5,
               dims=(0, 1)):
    """One frame as the figure scripts draw it: its origin b (a dot) and the columns of A times
    `scale` as arrows, axis k in :func:`axis_color`; on 2-D axes coordinates `dims` (0-based;
    columns `dims` of A, projected on rows `dims`), on 3-D axes the first three. ``frame`` is a
    Frame, an (A, b) pair or a JSON frame {"A", "b"}; a per-sample frame is drawn at its first
    sample with its origin's path dotted. `label` is written below the origin."""
    A, b, origins = _frame_samples(frame)
    if three_d:
        if origins is not None:
            ax.plot(origins[:, 0], origins[:, 1], origins[:, 2], ":", color=origin_color, lw=0.8)
        ax.scatter([b[0]], [b[1]], [b[2]], color=origin_color, s=10, alpha=alpha)
        for k in range(min(3, A.shape[1])):
            v = scale * A[:3, k]
            ax.plot([b[0], b[0] + v[0]], [b[1], b[1] + v[1]], [b[2], b[2] + v[2]],
                    color=FRAME_AXIS_COLORS[k], lw=lw, alpha=alpha)
        if label:
            ax.text(b[0], b[1], b[2], " " + label, fontsize=7, color=origin_color)
        return ax
    dims = list(dims)
    if origins is not None:
        ax.plot(origins[:, dims[0]], origins[:, dims[1]], ":", color=origin_color, lw=0.8)
    o = b[dims]
    ax.plot([o[0]], [o[1]], "o", color=origin_color, ms=3.5, alpha=alpha, zorder=zorder)
    for k in dims:
        tip = o + scale * A[dims, k]
        ax.annotate("", xy=tip, xytext=o, zorder=zorder,
                    arrowprops=dict(arrowstyle="-|>", color=axis_color(k), lw=lw,
                                    alpha=alpha, shrinkA=0, shrinkB=0, mutation_scale=9))
    if label:
        # Centred below the origin: an origin near the left or right edge keeps its label
        # inside the axes, off the tick labels.
        ax.annotate(label, o, xytext=(0, -5), textcoords="offset points", ha="center",
                    va="top", fontsize=7, color=origin_color, zorder=zorder)
    return ax


def draw_rotation_axes(ax, origins, rotations, scale: float, axes=(0, 1), *, lw: float = 1.1,
                       alpha: float = 0.9, zorder: int = 4):
    """Orientations along a path as small frames: at each origin (N x 2, the drawn position) the
    three columns of its rotation matrix (N x 3 x 3) times `scale`, projected on the drawn plane
    (rows `axes` of R, 0-based: the plane's coordinates as axes of the rotation), as lines in
    :func:`axis_color` (x red, y green, z blue). An axis seen end-on is drawn short."""
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    if origins.shape[0] != rotations.shape[0]:
        raise ValueError(f"{origins.shape[0]} origins but {rotations.shape[0]} rotations")
    rows = list(axes)
    for o, R in zip(origins, rotations):
        for k in range(3):
            tip = o + scale * R[rows, k]
            ax.plot([o[0], tip[0]], [o[1], tip[1]], color=axis_color(k), lw=lw, alpha=alpha,
                    solid_capstyle="round", zorder=zorder)
        ax.plot([o[0]], [o[1]], "o", color="0.15", ms=2.2, zorder=zorder)
    return ax


def frame_legend_handles(naxes: int = 2, dims=None):
    """Legend entries for :func:`draw_frame`'s axis colours: 'frame axis 1 (column 1 of A)', ...
    for the first `naxes` axes or the axes `dims` (0-based)."""
    dims = range(naxes) if dims is None else dims
    return [Line2D([], [], color=axis_color(k), lw=1.6,
                   label=f"frame axis {k + 1} (column {k + 1} of A)") for k in dims]


def plot_frame(frame, ax=None, *, dims=(0, 1), scale: float = 0.1, color="k", label=None,
               axis_styles=("-", "--")):
    """Draws one frame: its origin ``b`` (a marker) and its axes, the columns of ``A``
    (D x D) scaled by ``scale`` and drawn from ``b``, projected on ``dims``.

    ``frame`` is a Frame or an (A, b) pair (A D x D, b D). Column ``dims[0]`` of A is drawn
    with ``axis_styles[0]``, column ``dims[1]`` with ``axis_styles[1]``.
    """
    ax = _axes(ax)
    A, b = _frame_arrays(frame)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or b.shape != (A.shape[0],):
        raise ValueError(f"frame: A must be D x D and b D, got A {A.shape} and b {b.shape}")
    i, j = _check_dims(A.shape[0], dims)
    ax.plot([b[i]], [b[j]], marker="o", color=color, linestyle="none", markersize=5,
            label=label)
    for column, style in zip((i, j), axis_styles):
        tip = b + scale * A[:, column]
        ax.plot([b[i], tip[i]], [b[j], tip[j]], color=color, linestyle=style, linewidth=1.5)
    return ax


def _track(track) -> tuple[list, bool]:
    """A frame entry as ([(A, b), ...], per_sample): a Frame, an (A, b) pair, stacked arrays
    (A T x D x D, b T x D) or a list of T Frames / pairs."""
    if hasattr(track, "A"):
        return [_frame_arrays(track)], False
    if len(track) == 2 and not hasattr(track[0], "A") and np.ndim(track[0]) in (2, 3):
        A, b = (np.asarray(a, dtype=float) for a in track)
        if A.ndim == 2:
            return [(A, b)], False
        return list(zip(A, b)), True
    return [_frame_arrays(f) for f in track], True


def plot_frames(frames, ax=None, *, dims=(0, 1), scale: float = 0.1, colors=None):
    """Draws the P task parameters of a demonstration or a reproduction.

    ``frames`` is a list with one entry per frame, as ``tpgmm.Demonstration`` takes them: a
    Frame or an (A, b) pair (A D x D, b D), or per sample a list of T of them or stacked arrays
    (A T x D x D, b T x D). A per-sample frame is drawn at its first sample, with the path of
    its origin ``b`` as a dotted line. Frame j gets ``colors[j]``.
    """
    ax = _axes(ax)
    colors = colors or ["k", "tab:red", "tab:green", "tab:purple", "tab:brown"]
    for j, entry in enumerate(frames):
        color = colors[j % len(colors)]
        samples, per_sample = _track(entry)
        if per_sample:
            origins = np.array([b for _, b in samples])
            i, k = _check_dims(origins.shape[1], dims)
            ax.plot(origins[:, i], origins[:, k], color=color, linestyle=":", linewidth=1)
        plot_frame(samples[0], ax, dims=dims, scale=scale, color=color)
    return ax


def data_extent(arrays, ncoords=None) -> float:
    """The largest range over the first `ncoords` coordinates (None: all) of the stacked arrays
    (each N x D); 1 when there is no data or no range."""
    arrays = [np.asarray(a, dtype=float)[:, :ncoords] for a in arrays if len(a)]
    if not arrays:
        return 1.0
    extent = float(np.max(np.ptp(np.vstack(arrays), axis=0)))
    return extent if extent > 0.0 else 1.0


def _scale_for(matrices, extent: float, fraction: float, dims=None) -> float:
    """The factor that draws the longest column of the matrices A (rows and columns `dims`,
    None: all) as `fraction` of `extent`: frames stay visible whatever A's scale."""
    longest = 0.0
    for A in matrices:
        if dims is not None:
            A = A[np.ix_(list(dims), [d for d in dims if d < A.shape[1]])]
        longest = max(longest, float(np.max(np.linalg.norm(A, axis=0))))
    extent = extent if extent > 0 else 1.0
    return fraction * extent / longest if longest > 0.0 else fraction * extent


def frame_scale(frames, extent: float, naxes: int = 2, dims=None) -> float:
    """The scale for :func:`draw_frame` that draws the longest drawn column of A over `frames`
    (a list of frames, each at its first sample) as FRAME_FRACTION of `extent` (the pbdlib frames
    have columns of length 0.32). The columns and rows drawn are `dims` (0-based), by default
    the first `naxes`."""
    dims = list(range(naxes)) if dims is None else list(dims)
    return _scale_for([_frame_samples(f)[0] for f in frames], extent, FRAME_FRACTION, dims)


def _frame_scale(extent: float, frame_lists) -> float:
    """The scale that draws the longest axis (column of A) of these frames as 15 % of the
    data's extent."""
    return _scale_for([A for frames in frame_lists for entry in frames
                       for A, _ in _track(entry)[0]], extent, 0.15)


def plot_demonstrations(demos, ax=None, *, dims=(0, 1), show_frames: bool = True,
                        frame_scale: float | None = None, colors=None, labels: bool = True,
                        **line_kwargs):
    """Draws demonstrations (a list of Demonstration: y T x D each) and their frames.

    Each trajectory ``y[:, dims]`` is a line that starts at a dot; with ``show_frames`` every
    demonstration's frames are drawn in its colour (:func:`plot_frame`: origin ``b`` and the
    columns of ``A`` times ``frame_scale``; by default the longest column is drawn as 15 % of
    the data's extent).
    ``line_kwargs`` go to ``Axes.plot``.
    """
    ax = _axes(ax)
    demos = list(demos)
    if not demos:
        return ax
    i, j = _check_dims(demos[0].D, dims)
    colors = colors or _colors()
    scale = frame_scale
    if scale is None:
        scale = _frame_scale(data_extent([d.y for d in demos]), [d.frames for d in demos])
    for n, d in enumerate(demos):
        color = colors[n % len(colors)]
        y = np.asarray(d.y)
        ax.plot(y[:, i], y[:, j], color=color, label=d.name if labels else None, **line_kwargs)
        ax.plot([y[0, i]], [y[0, j]], marker=".", color=color, markersize=8)
        if show_frames:
            plot_frames(d.frames, ax, dims=(i, j), scale=scale, colors=[color])
    ax.set_xlabel(f"y[{i}]")
    ax.set_ylabel(f"y[{j}]")
    ax.set_aspect("equal", adjustable="datalim")
    return ax


def covariance_ellipse(center, covariance, *, n_std: float = 1.0, **patch_kwargs) -> Ellipse:
    """The ellipse ``{x : (x - c)^T S^-1 (x - c) = n_std^2}`` of a 2 x 2 covariance S about
    ``center`` (2), as a matplotlib Ellipse patch (``patch_kwargs`` go to it)."""
    S = np.asarray(covariance, dtype=float)
    if S.shape != (2, 2):
        raise ValueError(f"covariance must be 2 x 2, got {S.shape}")
    values, vectors = np.linalg.eigh(0.5 * (S + S.T))
    values = np.clip(values, 0.0, None)
    angle = np.degrees(np.arctan2(vectors[1, 1], vectors[0, 1]))  # of the major axis
    return Ellipse(xy=tuple(np.asarray(center, dtype=float)),
                   width=2.0 * n_std * np.sqrt(values[1]),
                   height=2.0 * n_std * np.sqrt(values[0]), angle=angle, **patch_kwargs)


def plot_reproduction(mean, sigma=None, ax=None, *, dims=(0, 1), every: int = 10,
                      n_std: float = 1.0, color="tab:blue", label=None, alpha: float = 0.15,
                      frames=None, frame_scale: float | None = None, **line_kwargs):
    """Draws a reproduction: the mean (T x D) as a line and, if ``sigma`` (T x D x D) is given,
    the ``n_std`` covariance ellipse of ``sigma[k][dims, dims]`` at every ``every``-th sample
    (and the last). ``frames`` (the reproduction's P task parameters, as for
    :func:`plot_frames`) are drawn too when given, scaled by ``frame_scale`` (default: the
    longest axis is 15 % of the mean's extent). ``line_kwargs`` go to ``Axes.plot``.

    ``mean, sigma = tpgmm.reproduce(skill, frames, t)`` gives the arrays.
    """
    ax = _axes(ax)
    mean = np.asarray(mean, dtype=float)
    if mean.ndim != 2:
        raise ValueError(f"mean must be T x D, got shape {mean.shape}")
    T, D = mean.shape
    i, j = _check_dims(D, dims)
    if sigma is not None:
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape != (T, D, D):
            raise ValueError(f"sigma must be T x D x D = {(T, D, D)}, got {sigma.shape}")
        if every < 1:
            raise ValueError(f"every must be at least 1, got {every}")
        samples = sorted(set(range(0, T, every)) | {T - 1})
        for k in samples:
            block = sigma[k][np.ix_((i, j), (i, j))]
            ax.add_patch(covariance_ellipse(mean[k, (i, j)], block, n_std=n_std,
                                            facecolor=color, edgecolor="none", alpha=alpha))
    ax.plot(mean[:, i], mean[:, j], color=color, label=label, **line_kwargs)
    if frames is not None:
        scale = frame_scale
        if scale is None:
            scale = _frame_scale(data_extent([mean]), [frames])
        plot_frames(frames, ax, dims=(i, j), scale=scale, colors=[color])
    ax.set_xlabel(f"y[{i}]")
    ax.set_ylabel(f"y[{j}]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    return ax


def _error_values(errors) -> tuple[list[str], list[float]]:
    if isinstance(errors, Mapping):
        return [str(k) for k in errors], [float(v) for v in errors.values()]
    names, values = [], []
    for e in errors:
        names.append(e.name)
        values.append(float(e.error))
    return names, values


def plot_errors(errors, ax=None, *, colors=None, annotate: bool = True):
    """Bar chart of the eq. 17 error (mean Euclidean distance) per demonstration.

    ``errors`` is one series, a list of DemoError (what :func:`tpgmm.evaluate` returns) or a
    mapping ``{demo name: error}``, or several, a mapping ``{series label: series}`` drawn as
    grouped bars (e.g. ``{"before": ..., "after": ...}``). Every series must name the same
    demonstrations in the same order. With ``annotate`` each bar shows its value.
    """
    ax = _axes(ax)
    is_multi = isinstance(errors, Mapping) and bool(errors) and not all(
        isinstance(v, (int, float, np.floating)) for v in errors.values())
    series = dict(errors) if is_multi else {None: errors}
    parsed = {label: _error_values(s) for label, s in series.items()}
    names = next(iter(parsed.values()))[0] if parsed else []
    for label, (n, _) in parsed.items():
        if n != names:
            raise ValueError(f"series {label!r} names {n}, expected {names}")
    colors = colors or _colors()
    x = np.arange(len(names))
    width = 0.8 / max(1, len(parsed))
    for s, (label, (_, values)) in enumerate(parsed.items()):
        offset = (s - (len(parsed) - 1) / 2.0) * width
        bars = ax.bar(x + offset, values, width, label=label, color=colors[s % len(colors)])
        if annotate:
            ax.bar_label(bars, fmt="%.3g", fontsize="small")
    ax.set_xticks(x, names)
    ax.set_ylabel("eq. 17 error (mean Euclidean distance)")
    if is_multi:
        ax.legend()
    return ax
