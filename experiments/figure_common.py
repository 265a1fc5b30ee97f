"""Drawing pieces shared by experiments/plot.py (the experiment figures) and
experiments/plot_skill.py (`tpgmm plot`): frames drawn at a visible size with one colour per frame
axis (and legend entries saying so), covariance ellipses, and a clear message when numpy or
matplotlib is missing.

Plain matplotlib (Agg backend) and numpy, as Debian's /usr/bin/python3 has them
(python3-matplotlib).
"""

import sys

# Exit status when a module is missing, after one line saying what to install (`tpgmm plot`
# then exits 1 and adds nothing).
MISSING_MODULE = 3

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: E402,F401
    import numpy as np  # noqa: E402
    from matplotlib.lines import Line2D  # noqa: E402
    from matplotlib.patches import Ellipse  # noqa: E402
except ImportError as e:  # pragma: no cover - depends on the machine
    print(f"plot: {e.name or e} is missing for {sys.executable}; install python3-matplotlib "
          "(apt-get install python3-matplotlib)", file=sys.stderr)
    sys.exit(MISSING_MODULE)

# Colour of frame axis k (column k of A): x red, y green, z blue, as in most robotics viewers.
FRAME_AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")
# Fraction of the data's extent the longest drawn frame axis takes.
FRAME_FRACTION = 0.12


def frame_samples(frame):
    """(A, b, origins) of a frame as the JSON files hold it: A and b of its first sample, and the
    path of its origin (T x D) when it is given per sample, else None."""
    A = np.asarray(frame["A"], dtype=float)
    b = np.asarray(frame["b"], dtype=float)
    if A.ndim == 3:
        return A[0], b[0], b
    return A, b, None


def frame_scale(frames, extent, naxes=2, dims=None):
    """The factor that draws the longest drawn column of A over `frames` (a list of JSON frames)
    as FRAME_FRACTION of `extent`: frames stay visible whatever A's scale (the pbdlib frames have
    columns of length 0.32). The columns and rows drawn are `dims` (0-based), by default the
    first `naxes`."""
    dims = list(range(naxes)) if dims is None else list(dims)
    longest = 0.0
    for f in frames:
        A, _, _ = frame_samples(f)
        cols = [d for d in dims if d < A.shape[1]]
        longest = max(longest, float(np.max(np.linalg.norm(A[np.ix_(dims, cols)], axis=0))))
    extent = extent if extent > 0 else 1.0
    return FRAME_FRACTION * extent / longest if longest > 0 else FRAME_FRACTION * extent


def axis_color(k):
    """Colour of frame axis k (0-based): red, green, blue, then greys."""
    return FRAME_AXIS_COLORS[k] if k < len(FRAME_AXIS_COLORS) else "0.45"


def data_extent(arrays, ncoords):
    """The largest range over the first `ncoords` coordinates of the stacked arrays."""
    arrays = [np.asarray(a, dtype=float)[:, :ncoords] for a in arrays if len(a)]
    if not arrays:
        return 1.0
    e = float(np.max(np.ptp(np.vstack(arrays), axis=0)))
    return e if e > 0 else 1.0


def draw_frame(ax, frame, scale, *, three_d=False, lw=1.6, alpha=1.0, label=None,
               origin_color="0.2", zorder=5, dims=(0, 1)):
    """One frame: its origin b (a dot) and the columns of A times `scale` as arrows, axis k in
    axis_color(k); on 2-D axes coordinates `dims` (0-based; columns `dims` of A, projected on
    rows `dims`), on 3-D axes the first three. A per-sample frame is drawn at its first sample
    with its origin's path dotted. `label` is written beside the origin."""
    A, b, origins = frame_samples(frame)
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
        return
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


def frame_legend_handles(naxes=2, dims=None):
    """Legend entries for the frame-axis colours: 'frame axis 1 (column 1 of A)', ... for the
    first `naxes` axes or the axes `dims` (0-based)."""
    dims = range(naxes) if dims is None else dims
    return [Line2D([], [], color=axis_color(k), lw=1.6,
                   label=f"frame axis {k + 1} (column {k + 1} of A)") for k in dims]


def ellipse(center, cov, n_std=1.0, **kwargs):
    """The n_std ellipse of a 2 x 2 covariance about a 2-vector, as an Ellipse patch."""
    S = np.asarray(cov, dtype=float)
    values, vectors = np.linalg.eigh(0.5 * (S + S.T))
    values = np.clip(values, 0.0, None)
    angle = np.degrees(np.arctan2(vectors[1, 1], vectors[0, 1]))
    return Ellipse(xy=tuple(np.asarray(center, dtype=float)), width=2 * n_std * np.sqrt(values[1]),
                   height=2 * n_std * np.sqrt(values[0]), angle=angle, **kwargs)


def save(fig, path, **kwargs):
    """Saves a figure to `path` (its extension gives the format) and closes it."""
    fig.savefig(path, bbox_inches="tight", **kwargs)
    plt.close(fig)
