#!/usr/bin/env python3
"""Demonstration sets for `tpgmm experiment chained pbdlib --data FILE` (learn the first demo, add
the others one at a time) beyond the shipped ones: more variation between demonstrations than the
paper's tasks (other shapes, different speeds and durations), and data/pbdlib-tpmpc01's
demonstrations with their derivatives as a 4-D set.

Usage: python3 scripts/chained_sets.py OUTDIR   (writes OUTDIR/{varied1,varied2,varied3,tpmpc01}.json)

Each varied set has 11 demonstrations (10 additions), D = 2, P = 2 frames (a start frame and a
goal frame, both rotated and placed at random). A demonstration is a blend, by a smooth step in
its own phase s in [0, 1], of a local shape in the start frame and one in the goal frame; the
shapes mix families (an arc, an S, a loop, a bump) with weights drawn per demonstration, the phase
runs at a warped speed (s = u^a, a drawn in [0.55, 1.8]) and the duration and sample count differ
(T in [140, 260] at dt = 0.01). Seeded: the same seed gives the same file.
"""
import json
import math
import random
import sys


def rot(a):
    return [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]


def apply(A, x):
    return [A[0][0] * x[0] + A[0][1] * x[1], A[1][0] * x[0] + A[1][1] * x[1]]


SHAPES = {
    "arc": lambda s: [s, 0.6 * math.sin(math.pi * s)],
    "s": lambda s: [s, 0.5 * math.sin(2 * math.pi * s)],
    "loop": lambda s: [s - 0.3 * math.sin(2 * math.pi * s), 0.4 * (1 - math.cos(2 * math.pi * s))],
    "bump": lambda s: [s, 0.8 * math.exp(-((s - 0.3) / 0.12) ** 2)],
}


def varied(seed, n=11):
    rng = random.Random(seed)
    names = list(SHAPES)
    demos = []
    for k in range(n):
        a1, a2 = rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        b1 = [rng.uniform(-1, 1), rng.uniform(-1, 1)]
        b2 = [rng.uniform(-1, 1), rng.uniform(-1, 1)]
        A1, A2 = rot(a1), rot(a2)
        w1 = [rng.random() ** 2 for _ in names]
        w2 = [rng.random() ** 2 for _ in names]
        s1, s2 = sum(w1), sum(w2)
        warp = rng.uniform(0.55, 1.8)
        T = rng.randint(140, 260)
        scale = rng.uniform(0.6, 1.4)
        t, y = [], []
        for i in range(T):
            u = i / (T - 1)
            s = u ** warp
            l1 = [0.0, 0.0]
            l2 = [0.0, 0.0]
            for w, name in zip(w1, names):
                p = SHAPES[name](s)
                l1 = [l1[0] + w / s1 * p[0] * scale, l1[1] + w / s1 * p[1] * scale]
            for w, name in zip(w2, names):
                p = SHAPES[name](1 - s)
                l2 = [l2[0] - w / s2 * p[0] * scale, l2[1] + w / s2 * p[1] * scale]
            g1 = apply(A1, l1)
            g2 = apply(A2, l2)
            h = s * s * (3 - 2 * s)
            x = [(1 - h) * (b1[d] + g1[d]) + h * (b2[d] + g2[d]) for d in range(2)]
            x = [x[d] + rng.gauss(0, 0.004) for d in range(2)]
            t.append(round(0.01 * (i + 1), 10))
            y.append(x)
        demos.append({
            "name": "v%d_%02d" % (seed, k + 1),
            "t": t,
            "y": y,
            "frames": [{"A": A1, "b": b1}, {"A": A2, "b": b2}],
        })
    return {
        "format": "tpgmm.demonstrations",
        "version": 1,
        "source": "scripts/chained_sets.py varied seed %d (generated)" % seed,
        "dim": 2,
        "frames": 2,
        "demos": demos,
    }


def tpmpc01(path):
    ref = json.load(open(path))
    demos = []
    for d in ref["demos"]:
        T = len(d["x"])
        demos.append({
            "name": d["name"],
            "t": [round(0.01 * (i + 1), 10) for i in range(T)],
            "y": d["x"],
            "frames": [{"A": f["A"], "b": f["b"]} for f in d["frames"]],
        })
    return {
        "format": "tpgmm.demonstrations",
        "version": 1,
        "source": "data/pbdlib-tpmpc01/reference.json demos: [y; y'] with the 4 x 4 frames",
        "dim": 4,
        "frames": 2,
        "demos": demos,
    }


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    import os

    os.makedirs(out, exist_ok=True)
    for seed in (1, 2, 3):
        json.dump(varied(seed), open(os.path.join(out, "varied%d.json" % seed), "w"))
    here = os.path.dirname(os.path.abspath(__file__))
    json.dump(tpmpc01(os.path.join(here, "..", "data", "pbdlib-tpmpc01", "reference.json")),
              open(os.path.join(out, "tpmpc01.json"), "w"))


if __name__ == "__main__":
    main()
