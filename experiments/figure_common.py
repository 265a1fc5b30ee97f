"""What experiments/plot.py (the experiment figures) and experiments/plot_skill.py (`tpgmm plot`)
share: the package's drawing module, tpgmm.plot (python/tpgmm/plot.py: frames drawn at a
visible size with one colour per frame axis and legend entries saying so, covariance ellipses,
extents), a clear message when numpy or matplotlib is missing, and save().

tpgmm.plot imports nothing of tpgmm, so it is loaded here by its path, without the compiled
module (the tool runs these scripts with Debian's /usr/bin/python3, whose path need not hold the
package): beside this script as tpgmm_plot.py (installed, <prefix>/share/tpgmm/experiments), or
at ../python/tpgmm/plot.py (the source tree).
"""

import importlib.util
import os
import sys

# Exit status when a module is missing, after one line saying what to install (`tpgmm plot`
# then exits 1 and adds nothing).
MISSING_MODULE = 3

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: E402,F401
    import numpy as np  # noqa: E402,F401
except ImportError as e:  # pragma: no cover - depends on the machine
    print(f"plot: {e.name or e} is missing for {sys.executable}; install python3-matplotlib "
          "(apt-get install python3-matplotlib)", file=sys.stderr)
    sys.exit(MISSING_MODULE)


def _load_package_plot():
    here = os.path.dirname(os.path.abspath(__file__))
    places = [os.path.join(here, "tpgmm_plot.py"),
              os.path.normpath(os.path.join(here, os.pardir, "python", "tpgmm", "plot.py"))]
    for path in places:
        if os.path.isfile(path):
            spec = importlib.util.spec_from_file_location("tpgmm_plot", path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            return module
    print("plot: tpgmm's drawing module (tpgmm/plot.py) is not in any of " + ", ".join(places),
          file=sys.stderr)
    sys.exit(1)


tplot = _load_package_plot()
covariance_ellipse = tplot.covariance_ellipse
data_extent = tplot.data_extent
draw_frame = tplot.draw_frame
frame_legend_handles = tplot.frame_legend_handles
frame_scale = tplot.frame_scale


def save(fig, path, **kwargs):
    """Saves a pyplot figure to `path` (its extension gives the format) and closes it."""
    fig.savefig(path, bbox_inches="tight", **kwargs)
    plt.close(fig)
