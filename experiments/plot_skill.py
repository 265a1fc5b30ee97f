#!/usr/bin/python3
"""The figure of `tpgmm plot`: draws a `tpgmm.plot` JSON (docs/FORMATS.md) that the tool wrote.

Usage: /usr/bin/python3 experiments/plot_skill.py DATA.json [--out FIG.png|FIG.svg]

Every number is computed by the tool (the library); this script only draws:

- one panel per frame j: the K Gaussians in frame j's own coordinates (the spatial part of
  mu(j, i), sigma(j, i)) as ellipses at 1 and 2 standard deviations, numbered 1..K, over the
  demonstrations seen from that frame (x = A^-1 (y - b)) and the frame's own axes;
- the global panel: the product Gaussians for the chosen task parameters, the reproduction
  (GMR mean and its covariance as 1-std ellipses along it), the demonstrations and the frames
  (one colour per frame axis, in the legend); with `tpgmm plot --executed TRAJ.json` also the
  LQT plan (dashed) and the states a closed-loop run visited (`tpgmm simulate`).

Skills with D > 2 are drawn on two spatial coordinates, by default the first two (`tpgmm plot
--coords I,J`, the JSON's 1-based "coords"); the titles say so.

A riemannian skill ("geometry": "riemannian", states with unit-quaternion parts) is drawn by its
positions: the coordinates "coords" of its Euclidean parts, the Gaussians' and the GMR
covariance's position blocks (their tangent-space covariances at rows "tangent_coords", the
position part of the tangent space being the positions' own) as the same ellipses, and the
reproduced orientation as small frames at the JSON's "orientation" samples: the three columns of
R(q) projected on the drawn plane (x red, y green, z blue), when the drawn coordinates are two
of an R3 part; the legend says so.
"""

import argparse
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from figure_common import (covariance_ellipse, data_extent, draw_frame,  # noqa: E402
                           frame_legend_handles, frame_scale, np, plt, save, tplot)
from matplotlib import patheffects  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

# Component colours: none of the frame-axis red, green and blue, so a Gaussian is never mistaken
# for a frame axis.
COMPONENT_COLORS = ["#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#bcbd22", "#7f7f7f",
                    "#6b4c9a", "#d98c00", "#0e8088"]
REPRO_COLOR = "#1f3fbf"
DEMO_COLOR = "#f0b000"
PLAN_COLOR = "#d62728"
EXECUTED_COLOR = "#111111"  # not the frame axes' green or any component colour


def component_color(i):
    return COMPONENT_COLORS[i % len(COMPONENT_COLORS)]


def covariance_rows(data, dims):
    """Where the drawn coordinates are in a Gaussian's covariance (time is variable 0): the
    coordinates themselves, or on the manifold their rows in the tangent space."""
    tangent = data.get("tangent_coords")
    return list(tangent) if tangent else [1 + d for d in dims]


def draw_gaussians(ax, mus, sigmas, dims, *, lw=1.2, rows=None):
    """Spatial coordinates `dims` (0-based, after time) of K Gaussians: filled 1-std and dashed
    2-std ellipses, the mean and its 1-based number. `rows`: the covariance's rows of those
    coordinates (default 1 + dims)."""
    v = [1 + d for d in dims]  # time is variable 0
    r = v if rows is None else list(rows)
    for i, (mu, S) in enumerate(zip(mus, sigmas)):
        mu = np.asarray(mu, dtype=float)[v]
        S = np.asarray(S, dtype=float)[np.ix_(r, r)]
        c = component_color(i)
        ax.add_patch(covariance_ellipse(mu, S, n_std=1.0, facecolor=c, edgecolor=c, alpha=0.3,
                                        lw=lw))
        ax.add_patch(covariance_ellipse(mu, S, n_std=2.0, facecolor="none", edgecolor=c, ls="--",
                                        lw=lw))
        ax.plot([mu[0]], [mu[1]], "+", color=c, ms=6)
        ax.annotate(str(i + 1), mu, xytext=(3, 3), textcoords="offset points", fontsize=9,
                    fontweight="bold", color=c, zorder=7,
                    path_effects=[patheffects.withStroke(linewidth=2.5, foreground="white")])


def gaussian_extent(mus, sigmas, dims, rows=None):
    """Corners of the 2-std boxes of the Gaussians, to include them in the axis limits."""
    v = [1 + d for d in dims]
    r = v if rows is None else list(rows)
    pts = []
    for mu, S in zip(mus, sigmas):
        mu = np.asarray(mu, dtype=float)[v]
        sd = np.sqrt(np.clip(np.diag(np.asarray(S, dtype=float)[np.ix_(r, r)]), 0, None))
        pts += [mu - 2 * sd, mu + 2 * sd]
    return np.array(pts)


def fit_limits(ax, points):
    """Equal-aspect limits around `points` (N x 2) with a margin."""
    points = np.asarray(points, dtype=float)
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = max(float(np.max(hi - lo)), 1e-12)
    centre = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo) + 0.06 * span
    ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
    ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
    ax.set_aspect("equal", adjustable="datalim")


def local_panel(ax, data, j, dims, projected):
    local = data["local"][j]
    rows = covariance_rows(data, dims)
    pts = [gaussian_extent(local["mu"], local["sigma"], dims, rows)]
    for d in data["demos"]:
        if "local" in d:
            x = np.asarray(d["local"][j], dtype=float)[:, dims]
            ax.plot(x[:, 0], x[:, 1], color="0.75", lw=0.8, zorder=0)
            pts.append(x)
    draw_gaussians(ax, local["mu"], local["sigma"], dims, rows=rows)
    stacked = np.vstack(pts)
    identity = {"A": np.eye(data["dim"]).tolist(), "b": [0.0] * data["dim"]}
    draw_frame(ax, identity, 0.15 * data_extent([stacked], 2), lw=1.2, alpha=0.7,
               label=f"frame {j + 1}", zorder=1, dims=dims)
    pts.append(np.zeros((1, 2)))
    fit_limits(ax, np.vstack(pts))
    a, b = (d + 1 for d in dims)
    gaussians = ("Gaussians' position blocks\n" if data.get("geometry") == "riemannian"
                 else "Gaussians ")
    ax.set_title(f"frame {j + 1}: the {data['K']} {gaussians}in its coordinates"
                 + (f" (x{a}, x{b})" if projected else ""), fontsize=9)
    ax.set_xlabel(f"x{a} (frame {j + 1})")
    ax.set_ylabel(f"x{b} (frame {j + 1})")
    ax.grid(alpha=0.2)


def global_panel(ax, data, dims, projected):
    situation = data["situation"]
    repro = data["reproduction"]
    rows = covariance_rows(data, dims)
    srows = [r - 1 for r in rows]  # the GMR covariance has no time row
    mean = np.asarray(repro["mean"], dtype=float)[:, dims]
    sigma = np.asarray(repro["sigma"], dtype=float)[:, srows][:, :, srows]
    demos = [d for d in data["demos"] if "y" in d]
    ys = [np.asarray(d["y"], dtype=float)[:, dims] for d in demos]
    extent = data_extent(ys + [mean], 2)
    all_frames = [f for d in data["demos"] for f in d["frames"]] + situation["frames"]
    scale = frame_scale(all_frames, extent, dims=dims)
    pts = [mean]

    shown = None
    for d, y in zip(demos, ys):
        if d["name"] == situation["name"]:
            shown = y
            continue
        ax.plot(y[:, 0], y[:, 1], color="0.78", lw=0.8, zorder=0)
        pts.append(y)
        for f in d["frames"]:
            draw_frame(ax, f, 0.6 * scale, lw=0.9, alpha=0.35, origin_color="0.6", dims=dims)
    if shown is not None:
        ax.plot(shown[:, 0], shown[:, 1], color=DEMO_COLOR, lw=3, zorder=1)
        pts.append(shown)

    mus = [p["mu"] for p in data["products"]]
    sigmas = [p["sigma"] for p in data["products"]]
    draw_gaussians(ax, mus, sigmas, dims, rows=rows)
    pts.append(gaussian_extent(mus, sigmas, dims, rows))

    T = mean.shape[0]
    for k in sorted(set(range(0, T, max(1, T // 25))) | {T - 1}):
        ax.add_patch(covariance_ellipse(mean[k], sigma[k], n_std=1.0, facecolor=REPRO_COLOR,
                                        edgecolor="none", alpha=0.12, zorder=2))
    ax.plot(mean[:, 0], mean[:, 1], color=REPRO_COLOR, lw=2, zorder=3)
    orientation = data.get("orientation")
    drawn_orientation = bool(orientation) and orientation.get("axes") is not None
    if drawn_orientation:
        tplot.draw_rotation_axes(ax, mean[orientation["samples"]], orientation["R"],
                                 0.6 * scale, orientation["axes"], zorder=6)
    run = data.get("controller")
    if run:
        planned = np.asarray(run["planned"], dtype=float)[:, dims]
        ax.plot(planned[:, 0], planned[:, 1], color=PLAN_COLOR, lw=1.5, ls="--", zorder=4)
        pts.append(planned)
        if run.get("executed") is not None:
            executed = np.asarray(run["executed"], dtype=float)[:, dims]
            ax.plot(executed[:, 0], executed[:, 1], color=EXECUTED_COLOR, lw=2, zorder=5)
            ax.plot(*executed[-1], "o", color=EXECUTED_COLOR, ms=5, zorder=5)
            pts.append(executed)
    for j, f in enumerate(situation["frames"]):
        draw_frame(ax, f, scale, lw=2.0, label=f"frame {j + 1}", dims=dims)
        pts.append(np.asarray(f["b"], dtype=float).reshape(-1, data["dim"])[:, dims])
    fit_limits(ax, np.vstack(pts))

    where = "" if situation["source"] == data.get("demos_file") else f" (from {situation['source']})"
    a, b = (d + 1 for d in dims)
    proj = f", projected on y{a}, y{b} of D = {data['dim']}" if projected else ""
    riemannian = data.get("geometry") == "riemannian"
    what = ("positions of the product Gaussians and reproduction, orientation as frames"
            if riemannian else "product Gaussians and reproduction")
    ax.set_title(f"global frame: {what} for the frames of "
                 f"'{situation['name']}'{where}{proj}", fontsize=9)
    ax.set_xlabel(f"y{a}")
    ax.set_ylabel(f"y{b}")
    ax.grid(alpha=0.2)

    handles = [Line2D([], [], color=REPRO_COLOR, lw=2, label="reproduction (GMR mean)"),
               Patch(facecolor=REPRO_COLOR, alpha=0.25, label="GMR covariance, 1 std"),
               Patch(facecolor="0.5", alpha=0.35, edgecolor="0.3",
                     label="Gaussians: 1 std (filled), 2 std (dashed)")]
    if riemannian:
        handles[1] = Patch(facecolor=REPRO_COLOR, alpha=0.25,
                           label="GMR covariance, 1 std (position block, tangent space)")
        handles[2] = Patch(facecolor="0.5", alpha=0.35, edgecolor="0.3",
                           label="Gaussians' position blocks: 1 std (filled), 2 std (dashed)")
        if drawn_orientation:
            n = len(orientation["samples"])
            handles.append(Line2D([], [], color="0.15", lw=0, marker="o", ms=3,
                                  label=f"orientation at {n} samples: axes of R(q) of the "
                                        f"reproduced quaternion, projected on y{a}, y{b}"))
            handles += [Line2D([], [], color=tplot.axis_color(k), lw=1.1,
                               label=f"R(q) axis {'xyz'[k]}") for k in range(3)]
        elif orientation:
            handles.append(Line2D([], [], color="none",
                                  label="orientation not drawn: the drawn coordinates are not "
                                        "two of one R3 part"))
    if shown is not None:
        handles.insert(0, Line2D([], [], color=DEMO_COLOR, lw=3,
                                 label=f"{situation['name']} (demonstration)"))
    if run:
        handles.append(Line2D([], [], color=PLAN_COLOR, lw=1.5, ls="--",
                              label=f"LQT plan (order {run['order']}, {run['target']} target)"))
        if run.get("executed") is not None:
            handles.append(Line2D([], [], color=EXECUTED_COLOR, lw=2, marker="o", ms=4,
                                  label="executed (closed loop; dot: end)"))
    if len(demos) > (1 if shown is not None else 0):
        handles.append(Line2D([], [], color="0.7", lw=0.8, label="other demonstrations"))
    handles += frame_legend_handles(dims=dims)
    ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0)


def draw(data, out):
    P = data["frames"]
    projected = data["dim"] > 2
    dims = [c - 1 for c in data.get("coords", [1, 2])]  # 1-based in the JSON
    ncols = max(P, 2)
    fig = plt.figure(figsize=(4.0 * ncols + 3.0, 4.0 + 6.5), layout="constrained")
    gs = fig.add_gridspec(2, ncols, height_ratios=[1.0, 1.8])
    for j in range(P):
        local_panel(fig.add_subplot(gs[0, j]), data, j, dims, projected)
    global_panel(fig.add_subplot(gs[1, :]), data, dims, projected)
    space = data.get("space")
    fig.suptitle(f"{os.path.basename(data['skill'])}: K = {data['K']} components, "
                 f"P = {P} frames, D = {data['dim']}"
                 + (f" (riemannian, space {' x '.join(space)})" if space else "")
                 + (f" (drawn: spatial coordinates {dims[0] + 1} and {dims[1] + 1})"
                    if projected else ""),
                 fontsize=11)
    save(fig, out, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data", help="the tpgmm.plot JSON the tool wrote")
    ap.add_argument("--out", help="figure to write (default: the JSON's 'figure')")
    a = ap.parse_args()
    with open(a.data) as f:
        data = json.load(f)
    if data.get("format") != "tpgmm.plot":
        print(f"plot_skill: {a.data} is not a tpgmm.plot JSON", file=sys.stderr)
        return 2
    out = a.out or data["figure"]
    draw(data, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
