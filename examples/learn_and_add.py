#!/usr/bin/env python3
"""Learn a skill from three demonstrations, add a fourth without the old data, plot both.

The pbdlib demo_TPGMR01 demonstrations (4 trajectories in 2-D, each with 2 frames) are
split: a TP-GMM with K = 3 is learned from demo01-03, then demo04 is added by one of the paper's
incremental techniques (default: model addition, §4.2), which never sees the old trajectories,
only the skill's memory of their frames and times. The figure shows the demonstrations with
their frames, the reproduction for demo04's frames before and after the addition (with the GMR
covariance), and the eq. 17 error of every demonstration before and after.

Run from the repository root after building (docs/PYTHON.md):

    PYTHONPATH=build/python /usr/bin/python3 examples/learn_and_add.py

It writes examples/out/learn_and_add.png (see --help for the options).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import tpgmm
import tpgmm.plot

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = Path(os.environ.get("TPGMM_DATA", HERE.parent / "data"))

ADD = {
    "addition": tpgmm.add_by_model_addition,
    "generative": tpgmm.add_generative,
    "direct": tpgmm.add_by_direct_update,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=Path,
                        default=DEFAULT_DATA / "pbdlib-tpgmr01" / "demos.json",
                        help="tpgmm.demonstrations file with demo01..demo04 (default: %(default)s)")
    parser.add_argument("--method", choices=sorted(ADD), default="addition",
                        help="incremental technique that adds demo04 (default: %(default)s)")
    parser.add_argument("-k", "--components", type=int, default=3, help="K (default: 3)")
    parser.add_argument("--out", type=Path, default=HERE / "out" / "learn_and_add.png",
                        help="figure to write (default: %(default)s)")
    args = parser.parse_args()

    demos = tpgmm.load_demonstrations(args.demos)
    by_name = {d.name: d for d in demos}
    old = [by_name[n] for n in ("demo01", "demo02", "demo03")]
    new = by_name["demo04"]

    # Learn from three demonstrations, then add the fourth from the skill alone.
    skill = tpgmm.fit(old, K=args.components)
    added, report = ADD[args.method](skill, [new])
    before = tpgmm.evaluate(skill, demos)
    after = tpgmm.evaluate(added, demos)

    print(f"learned from {', '.join(d.name for d in old)}: K={skill.model.K}, "
          f"{skill.fit.iterations} EM iterations ({skill.fit.stop})")
    print(f"added {new.name} by {report.method} in {report.seconds * 1e3:.1f} ms: "
          f"{report.message}")
    print("\neq. 17 error (mean Euclidean distance) per demonstration")
    print(f"{'demo':8} {'before':>10} {'after':>10}")
    for b, a in zip(before, after):
        print(f"{b.name:8} {b.error:10.5f} {a.error:10.5f}")
    print(f"{'mean':8} {tpgmm.mean_error(before):10.5f} {tpgmm.mean_error(after):10.5f}")

    # The figure: demonstrations, reproductions for demo04's frames before/after, errors.
    fig, axes = tpgmm.plot.subplots(2, 2, figsize=(11, 9.5))
    ax_demos, ax_before, ax_after, ax_errors = axes.flat
    tpgmm.plot.plot_demonstrations(demos, ax_demos)
    ax_demos.set_title("demonstrations and their frames (origin b, axes A)")
    ax_demos.legend(fontsize="small")
    for ax, s, title in ((ax_before, skill, "before: learned from demo01-03"),
                         (ax_after, added, f"after: demo04 added by {report.method}")):
        mean, sigma = tpgmm.reproduce(s, new.frames, new.t)
        tpgmm.plot.plot_demonstrations([new], ax, show_frames=False, colors=["0.4"],
                                       linestyle="--")
        tpgmm.plot.plot_reproduction(mean, sigma, ax, frames=new.frames,
                                     label="reproduction (mean, 1-sigma ellipses)")
        ax.set_title(f"{title}\neq. 17 error on demo04: {tpgmm.error(mean, new.y):.4f}")
        ax.legend(fontsize="small")
    # The same limits for both reproductions, so that they compare at a glance.
    for axis in ("x", "y"):
        lims = [getattr(ax, f"get_{axis}lim")() for ax in (ax_before, ax_after)]
        lo, hi = min(l[0] for l in lims), max(l[1] for l in lims)
        for ax in (ax_before, ax_after):
            getattr(ax, f"set_{axis}lim")(lo, hi)
            ax.set_aspect("equal", adjustable="box")
    tpgmm.plot.plot_errors({"before": before, "after": after}, ax_errors)
    ax_errors.set_title("error per demonstration (demo04 is the added one)")

    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"\nfigure written to {args.out}")


if __name__ == "__main__":
    main()
