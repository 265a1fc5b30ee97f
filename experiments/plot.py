#!/usr/bin/python3
"""Figures of the paper's experiments from what `tpgmm experiment` writes.

Usage: /usr/bin/python3 experiments/plot.py DIR [--out FIGDIR]

Reads every DIR/*.json with "format": "tpgmm.experiment" and writes PNG and SVG into FIGDIR
(default DIR/figures):

  NAME_reproduction   reproductions against the demonstrations, frames drawn (Fig. 2, 7, 11)
  NAME_added          eq. 17 error of each added demonstration (Fig. 3, 6, 12, 16)
  NAME_learned        eq. 17 error of each learned demonstration (Fig. 4, 13)
  summary             every test, grouped by learned / added (Fig. 17)
  normalised          error and time normalised per test, averaged (Fig. 18)
  NAME_orientation    with a quaternion part (sleeve, distant): the orientation error over time
                      of the run that adds all candidates together, Euclidean (dashed) against
                      Riemannian (solid) geometry, and the reproduced quaternions' norm
  chained             from DIR/chained.json (`tpgmm experiment chained`): error / batch and drift
                      against the number of chained additions
  control             from DIR/control.json (`tpgmm experiment control`): per task, the executed
                      paths over the reproduction and its covariance ellipses, pushed at the
                      smallest and largest trace of Sigmahat (left), and with the object moving
                      during execution, online controller against the plan for the initial frames
                      (right)
  control_orientation from DIR/control.json's "orientation": on the sleeve, the controller on the
                      manifold (riemannian skill) against the Euclidean one: the angle of each to
                      the demonstration over time for one added situation (left), and the angle
                      of each pushed run to its undisturbed run (right)

Plain matplotlib (Agg backend) and numpy, as Debian's /usr/bin/python3 has them.
"""

import argparse
import glob
import json
import os
import sys

# The package's drawing module tpgmm.plot (frames, their axis colours, ellipses) through
# figure_common.py, shared with plot_skill.py (and a clear message when numpy or matplotlib is
# missing); installed beside this script in <prefix>/share/tpgmm/experiments.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from figure_common import (covariance_ellipse, draw_frame, frame_legend_handles, frame_scale,  # noqa: E402
                           np, plt)
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

COLORS = {"existing": "#00bcd4", "generative": "#2ca02c", "addition": "#d62728",
          "direct": "#e377c2", "stats": "#ff7f0e", "batch": "#1f3fbf"}
LINES = {"existing": ("k", "--"), "generative": ("#2ca02c", "--"), "addition": ("#d62728", "--"),
         "direct": ("#e377c2", "-."), "stats": ("#ff7f0e", "-"), "batch": ("#1f3fbf", ":")}
METHODS = ["existing", "generative", "addition", "direct", "stats", "batch"]


def register_methods(exps):
    """The techniques come from the library's registry (tpgmm add --list-methods): one this
    script does not know yet is drawn too, before batch, in a neutral style."""
    for exp in exps:
        for row in exp["summary"]:
            m = row["method"]
            if m not in METHODS:
                METHODS.insert(METHODS.index("batch"), m)
                LINES.setdefault(m, ("0.35", "-"))


def save(fig, outdir, name):
    for ext in ("png", "svg"):
        fig.savefig(os.path.join(outdir, f"{name}.{ext}"), dpi=120, bbox_inches="tight")
    plt.close(fig)
    print(f"plot: {os.path.join(outdir, name)}.png/.svg")


def method(run, name):
    for m in run["methods"]:
        if m["method"] == name:
            return m
    return None


def error_of(m, demo):
    for e in m["errors"]:
        if e["demo"] == demo:
            return np.nan if e["error"] is None else e["error"]
    return np.nan


def draw_frames(ax, frames, dim, extent):
    """The task parameters of a panel, the longest frame axis drawn as 12 % of the data's extent
    (visible whatever the scale of A), each axis in its colour (frame_legend_handles)."""
    scale = frame_scale(frames, extent, 2 if dim == 2 else 3)
    for j, f in enumerate(frames):
        draw_frame(ax, f, scale, three_d=dim != 2, lw=1.6, label=f"frame {j + 1}")


def reproduction_panel(ax, exp, run, demo_name, title):
    demos = {d["name"]: d for d in exp["demos"]}
    dim = len(demos[demo_name]["y"][0])
    pos = (lambda y: (y[:, 0], y[:, 1])) if dim == 2 else (lambda y: (y[:, 0], y[:, 1], y[:, 2]))
    ys = [np.array(d["y"]) for d in exp["demos"]]
    extent = max(np.ptp(np.vstack(ys)[:, :min(dim, 3)], axis=0))
    for d in exp["demos"]:
        if d["name"] != demo_name:
            ax.plot(*pos(np.array(d["y"])), color="0.8", lw=0.8)
    target = demos[demo_name]
    ax.plot(*pos(np.array(target["y"])), color="#f0c000", lw=3, label=f"{demo_name} (demonstration)")
    for name in METHODS:
        m = method(run, name)
        if m is None or m["failed"]:
            continue
        for r in m["reproductions"]:
            if r["demo"] == demo_name:
                c, ls = LINES[name]
                ax.plot(*pos(np.array(r["mean"])), color=c, ls=ls, lw=1.5, label=name)
    draw_frames(ax, target["frames"], 2 if dim == 2 else 3, extent)
    ax.set_title(title, fontsize=9)
    handles, _ = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], color="0.8", lw=0.8, label="other demonstrations"))
    handles += frame_legend_handles(2 if dim == 2 else 3)
    if dim == 2:
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1),
                  ncol=3, frameon=False)
    else:
        allpos = np.vstack(ys)[:, :3]
        box = np.maximum(np.ptp(allpos, axis=0), 0.25 * extent)
        ax.set_box_aspect(box, zoom=0.9)
        # A short axis gets fewer ticks so that its labels do not run into each other.
        for axis, length in zip((ax.xaxis, ax.yaxis, ax.zaxis), box / box.max()):
            axis.set_major_locator(MaxNLocator(nbins=max(2, int(round(6 * length)))))
        ax.tick_params(labelsize=7, pad=1)
        ax.set_xlabel("x (m)", fontsize=8, labelpad=2)
        ax.set_ylabel("y (m)", fontsize=8, labelpad=2)
        ax.set_zlabel("z (m)", fontsize=8, labelpad=2)
        ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0.0),
                  ncol=3, frameon=False)


def plot_reproduction(exp, outdir):
    runs = exp["runs"]
    first, last = runs[0], runs[-1]
    panels = [(first, first["added"][0], f"{exp['experiment']}: {first['id']}, frames of {first['added'][0]}"),
              (last, exp["learn"][0], f"{exp['experiment']}: {last['id']}, frames of learned {exp['learn'][0]}")]
    dim = len(exp["demos"][0]["y"][0])
    fig = plt.figure(figsize=(13, 6) if dim == 2 else (13, 7))
    for k, (run, demo, title) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1, projection=None if dim == 2 else "3d")
        reproduction_panel(ax, exp, run, demo, title)
    save(fig, outdir, f"{exp['experiment']}_reproduction")


def bars(ax, labels, series, ylabel):
    n = len(series)
    width = 0.8 / max(n, 1)
    x = np.arange(len(labels))
    for k, (name, values) in enumerate(series):
        ax.bar(x + (k - (n - 1) / 2) * width, values, width, label=name, color=COLORS.get(name, None))
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=45 if len(labels) > 8 else 0, ha="right" if len(labels) > 8 else "center",
                       fontsize=8)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)


def plot_added(exp, outdir):
    singles = [r for r in exp["runs"] if not r["together"]]
    together = [r for r in exp["runs"] if r["together"]]
    panels = []
    if singles:
        labels = [r["added"][0] for r in singles]
        series = [(name, [error_of(method(r, name), r["added"][0]) for r in singles]) for name in METHODS]
        panels.append(("each added alone", labels, series))
    if together:
        r = together[-1]
        series = [(name, [error_of(method(r, name), d) for d in r["added"]]) for name in METHODS]
        panels.append((r["id"] + " together", r["added"], series))
    widest = max(len(labels) for _, labels, _ in panels)
    fig, axs = plt.subplots(1, len(panels), figsize=(14 if widest >= 10 else 6.5 * len(panels), 4.2),
                            squeeze=False)
    for ax, (title, labels, series) in zip(axs[0], panels):
        bars(ax, labels, series, "eq. 17 error (mean Euclidean distance)")
        ax.set_title(f"{exp['experiment']}: error of the added demonstrations, {title}", fontsize=9)
    save(fig, outdir, f"{exp['experiment']}_added")


def plot_learned(exp, outdir):
    singles = [r for r in exp["runs"] if not r["together"]]
    together = [r for r in exp["runs"] if r["together"]]
    panels = []
    if singles:
        series = [(name, [np.nanmean([error_of(method(r, name), d) for r in singles]) for d in exp["learn"]])
                  for name in METHODS]
        panels.append((f"mean over the {len(singles)} single additions", series))
    if together:
        r = together[-1]
        series = [(name, [error_of(method(r, name), d) for d in exp["learn"]]) for name in METHODS]
        panels.append((r["id"], series))
    fig, axs = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 4.2), squeeze=False)
    for ax, (title, series) in zip(axs[0], panels):
        bars(ax, exp["learn"], series, "eq. 17 error (mean Euclidean distance)")
        ax.set_title(f"{exp['experiment']}: error of the learned demonstrations, {title}", fontsize=9)
    save(fig, outdir, f"{exp['experiment']}_learned")


def summary_rows(exps):
    rows = []
    for exp in exps:
        for s in exp["summary"]:
            rows.append((exp["experiment"], s))
    return rows


def plot_summary(exps, outdir):
    groups = []
    for exp in exps:
        scen = sorted({s["scenario"] for s in exp["summary"]}, reverse=True)
        for sc in scen:
            for role in ("learned", "added"):
                vals = {s["method"]: s[role] for s in exp["summary"] if s["scenario"] == sc}
                groups.append((f"{exp['experiment']}\n{sc}\n{role}", vals))
    labels = [g[0] for g in groups]
    series = [(m, [np.nan if g[1].get(m) is None else g[1][m] for g in groups]) for m in METHODS]
    fig, ax = plt.subplots(figsize=(max(8, 1.1 * len(groups)), 4.8))
    bars(ax, labels, series, "eq. 17 error (mean Euclidean distance)")
    ax.set_xticklabels(labels, rotation=0, fontsize=7, ha="center")
    ax.set_title("All tests: mean error by demonstration type (cf. paper Fig. 17)", fontsize=10)
    save(fig, outdir, "summary")


def plot_normalised(exps, outdir):
    # Per test and scenario: each method's error (learned, added) and time divided by the largest
    # over the methods; then the mean over tests.
    acc = {m: {"learned": [], "added": [], "time": []} for m in METHODS}
    for exp in exps:
        for sc in {s["scenario"] for s in exp["summary"]}:
            rows = [s for s in exp["summary"] if s["scenario"] == sc]
            for key, field in (("learned", "learned"), ("added", "added"), ("time", "seconds")):
                vals = [r[field] for r in rows if r[field] is not None]
                top = max(vals) if vals else np.nan
                for r in rows:
                    if r[field] is not None and top > 0:
                        acc[r["method"]][key].append(r[field] / top)
    labels = ["error, learned", "error, added", "time"]
    series = [(m, [np.mean(acc[m][k]) if acc[m][k] else np.nan for k in ("learned", "added", "time")])
              for m in METHODS]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    bars(ax, labels, series, "normalised (1 = the largest of the methods in a test)")
    ax.set_ylim(0, 1.1)
    ax.set_title("Normalised error and time, mean over the tests (cf. paper Fig. 18)", fontsize=10)
    save(fig, outdir, "normalised")


def plot_orientation(exp, outdir):
    """The geodesic angle between reproduced and demonstrated orientation against time, averaged
    over the added demonstrations (left) and the learned ones (right), for every method in both
    geometries of the run that adds all candidates together."""
    runs = [r for r in exp["runs"] if r.get("pose") and r["together"]]
    if not runs:
        return
    run = runs[-1]
    demos = {d["name"]: d for d in exp["demos"]}
    fig, axs = plt.subplots(1, 2, figsize=(13, 4.2), squeeze=False)
    for ax, role in zip(axs[0], ("added", "learned")):
        for p in run["pose"]:
            if p["failed"]:
                continue
            rows = [e for e in p["errors"] if e["role"] == role and "angle_deg" in e]
            if not rows:
                continue
            t = np.asarray(demos[rows[0]["demo"]]["t"], dtype=float)
            y = np.mean([np.asarray(e["angle_deg"], dtype=float) for e in rows], axis=0)
            riem = p["geometry"] == "riemannian"
            ax.plot(t[: len(y)], y, color=COLORS.get(p["method"], "0.35"), ls="-" if riem else "--",
                    lw=1.6 if riem else 1.0,
                    label=f"{p['method']} ({'riemannian' if riem else 'euclidean'})")
        ax.set_xlabel("t")
        ax.set_ylabel("orientation error (degrees, geodesic)")
        ax.set_title(f"{exp['experiment']}: {run['id']} together, mean over the {role} "
                     "demonstrations", fontsize=9)
        ax.set_ylim(bottom=0)
    handles, labels = axs[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=7, bbox_to_anchor=(0.5, -0.1))
    save(fig, outdir, f"{exp['experiment']}_orientation")


# ---- chained additions (`tpgmm experiment chained`, DIR/chained.json) --------------------------
def plot_chained(doc, outdir):
    """Per task: error / batch error against the number of additions for every technique, and
    the drift of the model against batch (largest prior difference, mean log det ratio)."""
    colors = COLORS
    tasks = doc["tasks"]
    fig, axes = plt.subplots(3, len(tasks), figsize=(4.2 * len(tasks), 9.5), squeeze=False)
    for c, task in enumerate(tasks):
        steps = task["steps"]
        x = [s["additions"] for s in steps]
        names = [m["method"] for m in steps[0]["methods"] if m["method"] != "batch"]
        for row, key, label in ((0, "ratio", "error / batch error"),
                                (1, "prior_drift", "largest |prior - batch prior|"),
                                (2, "logdet_drift", "mean log det(Sigma / Sigma_batch)")):
            ax = axes[row][c]
            for name in names:
                y = [next(m for m in s["methods"] if m["method"] == name)[key] for s in steps]
                y = [np.nan if v is None else v for v in y]
                ax.plot(x, y, "o-", color=colors.get(name, None), label=name, ms=3)
            ax.axhline(1.0 if key == "ratio" else 0.0, color=COLORS["batch"], ls=":", lw=1,
                       label="batch")
            if key == "ratio":
                ax.axhline(1.02, color="0.6", ls="--", lw=0.8, label="1.02 x batch")
                ax.set_title(f"{task['task']} (K = {task['K']})")
            ax.set_ylabel(label)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            if row == 2:
                ax.set_xlabel("additions (chained, one demonstration each)")
        axes[0][c].legend(fontsize=7)
    fig.tight_layout()
    save(fig, outdir, "chained")


# ---- GMR against linear quadratic tracking (`tpgmm experiment control`, DIR/control.json) ------
PUSH_COLORS = {"mid-time": "#7f7f7f", "smallest Sigmahat": "#2ca02c", "largest Sigmahat": "#d62728"}
MOVING_STYLE = {"online controller": ("#1f3fbf", "-", 2.0),
                "plan for the initial frames": ("#ff7f0e", "--", 1.6),
                "gmr of the moving frames": ("0.35", ":", 1.2)}


def reproduction_backdrop(ax, task, every=8):
    """The demonstrations (grey), the reproduction of the situation (black) and its 1-sigma
    covariance ellipses every `every` samples."""
    for d in task["demos"]:
        y = np.asarray(d["y"], dtype=float)
        ax.plot(y[:, 0], y[:, 1], color="0.85", lw=0.8, zorder=1)
    sit = task["situation"]
    mean = np.asarray(sit["mean"], dtype=float)
    for k in range(0, len(mean), every):
        ax.add_patch(covariance_ellipse(mean[k], np.asarray(sit["sigma"][k])[:2, :2], n_std=1.0,
                                        facecolor="#9ecae1", edgecolor="#6baed6", alpha=0.35,
                                        lw=0.5, zorder=2))
    ax.plot(mean[:, 0], mean[:, 1], color="k", lw=1.2, zorder=3, label="reproduction (GMR mean)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def control_push_panel(ax, task):
    reproduction_backdrop(ax, task)
    push = task["push"]
    plan = np.asarray(task["situation"]["plan"], dtype=float)
    ax.plot(plan[:, 0], plan[:, 1], color="#1f3fbf", ls="--", lw=1.0, zorder=4,
            label="LQT plan (no push)")
    unit = "s" if push["seconds"] else "time units"
    for run in push["runs"]:
        path = np.asarray(run["path"], dtype=float)
        k, m = run["sample"], min(run["sample"] + push["later"], len(path) - 1)
        c = PUSH_COLORS.get(run["where"], "0.3")
        # The return: from the push to 20 % of the horizon later.
        seg = path[k:k + push["later_horizon"] + 1]
        ax.plot(seg[:, 0], seg[:, 1], color=c, lw=1.8, zorder=5,
                label=f"pushed at {run['where']} (t = {run['t']:.2f}, variance along the push "
                      f"{run['variance']:.2g}): {run['deviation']:.2g} off "
                      f"{push['later_t']:.2g} {unit} later")
        ax.annotate("", xy=path[k], xytext=plan[k], zorder=6,
                    arrowprops=dict(arrowstyle="-|>", color=c, lw=1.2, shrinkA=0, shrinkB=0))
        ax.plot(*path[m], "o", color=c, ms=4, zorder=6)
        ax.plot(*plan[m], "x", color=c, ms=5, zorder=6)
    ax.set_title(f"{task['task']}: a push of {np.linalg.norm(push['dy']):.3g} "
                 f"(frames of {task['situation']['demo']}); o = {push['later_t']:.2g} later, "
                 "x = the plan then", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1,
              frameon=False)


def control_moving_panel(ax, task):
    reproduction_backdrop(ax, task)
    mv = task["moving"]
    a, b = np.asarray(mv["from"], dtype=float), np.asarray(mv["to"], dtype=float)
    ax.annotate("", xy=b, xytext=a, zorder=6,
                arrowprops=dict(arrowstyle="-|>", color="#9467bd", lw=1.5, ls=":"))
    ax.plot(*a, "s", color="#9467bd", mfc="none", ms=7, zorder=6, label="object, initial")
    ax.plot(*b, "s", color="#9467bd", ms=7, zorder=6,
            label=f"object, final (moves over t = {mv['t0']:.2g}..{mv['t1']:.2g})")
    for run in mv["runs"]:
        path = np.asarray(run["path"], dtype=float)
        c, ls, lw = MOVING_STYLE.get(run["method"], ("0.3", "-", 1.0))
        ax.plot(path[:, 0], path[:, 1], color=c, ls=ls, lw=lw, zorder=5,
                label=f"{run['method']}: {run['distance']:.3g} from the final position")
        ax.plot(*path[run["sample"]], "o", color=c, ms=4, zorder=6)
    ax.set_title(f"{task['task']}: the object (frame {mv['frame'] + 1}) moves during execution; "
                 f"the controller replanned {mv['replans']} times", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1,
              frameon=False)


def plot_control_orientation(doc, outdir):
    """The sleeve's orientation under the two controllers (control.json "orientation")."""
    o = doc.get("orientation")
    if not o:
        return
    style = {"riemannian": ("#1f3fbf", "-", 1.8), "euclidean": ("#d6336c", "--", 1.4)}
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 4.2))
    shown = o["shown"]
    t = np.asarray(shown["t"], dtype=float)
    for geometry in ("riemannian", "euclidean"):
        color, ls, lw = style[geometry]
        a.plot(t, shown[geometry], color=color, ls=ls, lw=lw,
               label=f"{geometry} skill's controller"
                     f"{' (on the manifold)' if geometry == 'riemannian' else ' (quaternion as 4 numbers)'}")
    a.set_xlabel("t")
    a.set_ylabel("angle to the demonstration (degrees)")
    a.set_title(f"sleeve, {shown['demo']} (added): the controller's orientation against the "
                "demonstration's", fontsize=9)
    a.set_ylim(bottom=0)
    a.legend(fontsize=8)
    push = o["push"]
    t = np.asarray(push["t"], dtype=float)
    for run in push["runs"]:
        color, ls, lw = style[run["geometry"]]
        a_ = np.asarray(run["angle"], dtype=float)
        b.plot(t, a_, color=color, ls=ls, lw=lw, label=f"{run['geometry']}: within 3 degrees after "
               f"{run['within3']:.2f}" if run["within3"] is not None else run["geometry"])
    b.axvline(push["at"], color="0.6", lw=0.8)
    b.set_xlim(push["at"] - 0.1, push["at"] + 0.4)
    b.set_xlabel("t")
    b.set_ylabel("angle to the undisturbed run (degrees)")
    turn = 2 * np.linalg.norm(push["tangent"]) * 180 / np.pi
    b.set_title(f"{push['demo']}: the orientation turned by {turn:.1f} degrees about x at "
                f"t = {push['at']:g}", fontsize=9)
    b.legend(fontsize=8)
    fig.tight_layout()
    save(fig, outdir, "control_orientation")


def plot_control(doc, outdir):
    tasks = doc["tasks"]
    fig, axes = plt.subplots(len(tasks), 2, figsize=(13, 6.2 * len(tasks)), squeeze=False)
    for row, task in enumerate(tasks):
        control_push_panel(axes[row][0], task)
        control_moving_panel(axes[row][1], task)
    fig.suptitle(f"GMR against linear quadratic tracking (order {doc['order']}, r = {doc['r']:g}):"
                 " ellipses 1 sigma of the reproduction", fontsize=10)
    fig.tight_layout()
    save(fig, outdir, "control")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", help="directory with the experiment JSON files")
    ap.add_argument("--out", help="figure directory (default DIR/figures)")
    a = ap.parse_args()
    exps, chained, control = [], None, None
    order = ["sweeping", "grid", "sleeve", "distant", "pbdlib"]
    for path in sorted(glob.glob(os.path.join(a.dir, "*.json"))):
        with open(path) as f:
            try:
                d = json.load(f)
            except json.JSONDecodeError:
                continue
        if not isinstance(d, dict):
            continue
        if d.get("format") == "tpgmm.experiment":
            exps.append(d)
        elif d.get("format") == "tpgmm.control":
            control = d
        elif d.get("format") == "tpgmm.chained":
            chained = d
    if not exps and chained is None and control is None:
        print(f"plot: no tpgmm.experiment, chained or tpgmm.control JSON in {a.dir}",
              file=sys.stderr)
        return 2
    outdir = a.out or os.path.join(a.dir, "figures")
    os.makedirs(outdir, exist_ok=True)
    if chained is not None:
        plot_chained(chained, outdir)
    if control is not None:
        plot_control(control, outdir)
        plot_control_orientation(control, outdir)
    if exps:
        exps.sort(key=lambda e: order.index(e["experiment"]) if e["experiment"] in order else 99)
        register_methods(exps)
        for exp in exps:
            plot_reproduction(exp, outdir)
            plot_added(exp, outdir)
            plot_learned(exp, outdir)
            plot_orientation(exp, outdir)
        plot_summary(exps, outdir)
        plot_normalised(exps, outdir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
