#!/usr/bin/python3
"""Writes the seed corpora of the import and studio fuzz targets (fuzz/seeds/{csv,npy,npz,frames,
studio}/) from the cases of tests/test_import.cpp and tests/studio/test_studio_api.py.

    /usr/bin/python3 fuzz/make_seeds.py [TOOL]   # needs numpy; TOOL: a built `tpgmm`

Without TOOL the studio's seeds (which need `tpgmm generate` and `tpgmm fit`) are not written.

Deterministic (fixed numbers; np.save / np.savez / np.savez_compressed of the test's arrays),
so re-running it rewrites the same files. Every seed is small (< 32 KiB, under the targets'
-max_len in scripts/fuzz.sh).
"""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent / "seeds"


def put(target: str, name: str, data: bytes | str) -> None:
    if isinstance(data, str):
        data = data.encode()
    assert len(data) < 32768, (target, name, len(data))
    (HERE / target / name).write_bytes(data)


# ---- CSV: tests/test_import.cpp ImportCsv and ImportBadInput.Csv --------------------------------

CSV = {
    "bom_comments_crlf.csv": "\xef\xbb\xbf# recorded 2024-01-01\n t , x ,y\r\n0.5, 1.25, -2\r\n\n"
                             "# a comment between rows\n  0.75 ,+3e-1,4.5e2\n1.0,-0.0,1e-300\n\n",
    "demo_column.csv": "x,demo,t,y,z\n1,b,0.1,2,3\n4,a,0.1,5,6\n7,b,0.2,8,9\n10,\"a\",0.3,11,12\n",
    "seventeen_digits.csv": "t,y\n0,0.10000000000000001\n1,0.33333333333333331\n"
                            "2,1.0000000000000002\n3,3.4584595208887258e-323\n"
                            "4,-0.2857142857142857\n",
    "non_numeric.csv": "t,x,y\n0.1,1,2\n0.2,abc,3\n",
    "empty_cell.csv": "t,x,y\n0.1,1,2\n0.2,,3\n",
    "no_header.csv": "0.1,1,2\n0.2,1,3\n",
    "ragged.csv": "# c\nt,x,y\n0.1,1,2\n0.2,1\n",
    "nan.csv": "t,x,y\n0.1,1,2\n0.2,nan,3\n",
    "overflow.csv": "t,x,y\n0.1,1e999,2\n",
    "not_increasing.csv": "t,x,y\n0.1,1,2\n0.3,1,2\n0.2,1,2\n",
    "repeated_in_demo.csv": "demo,t,x\nA,0.1,1\nB,0.1,2\nA,0.1,3\n",
    "empty_demo_name.csv": "demo,t,x\n,0.1,1\n",
    "duplicate_column.csv": "t,x,x\n0.1,1,2\n",
    "only_t.csv": "t,demo\n0.1,a\n",
    "quoted_names.csv": "'t', \"demo\" ,x\n0.1,' a b ',1\n0.2,\"'q'\",2\n0.3,' a b ',3\n",
}


def pbdlib_csv() -> str:
    # The first demonstrations of data/pbdlib-tpgmm01 as one CSV with a demo column (ImportRoundTrip).
    root = Path(__file__).resolve().parents[1] / "data" / "pbdlib-tpgmm01" / "demos.json"
    demos = json.loads(root.read_text())["demos"][:2]
    lines = ["demo,t,x,y"]
    for d in demos:
        t = d["t"] if isinstance(d["t"], list) else [
            d["t"]["t0"] + (d["t"]["t1"] - d["t"]["t0"]) * k / (d["t"]["T"] - 1)
            for k in range(d["t"]["T"])]
        for k in range(0, len(t), 4):
            lines.append(f"{d['name']},{t[k]!r},{d['y'][k][0]!r},{d['y'][k][1]!r}")
    return "\n".join(lines) + "\n"


# ---- NumPy: the test's 3 x 3 array, every dtype, order and version ------------------------------

def sample_array() -> np.ndarray:
    return np.array([[0.1 * (r + 1), r + 0.5, -(r + 0.25)] for r in range(3)])


def npy_bytes(a: np.ndarray, version=None) -> bytes:
    b = io.BytesIO()
    if version is None:
        np.save(b, a)
    else:
        np.lib.format.write_array(b, a, version=version)
    return b.getvalue()


def forge(npy: bytes, old: bytes, new: bytes) -> bytes:
    """Replaces `old` by `new` in the header, taking the difference out of its space padding."""
    out = npy.replace(old, new, 1)
    grow = len(new) - len(old)
    pad = out.index(b"\n", 10)
    assert out[pad - grow:pad] == b" " * grow
    return out[:pad - grow] + out[pad:]


def npy_seeds() -> dict[str, bytes]:
    a = sample_array()
    out = {
        "f8.npy": npy_bytes(a),
        "f8_fortran.npy": npy_bytes(np.asfortranarray(a)),
        "f8_v2.npy": npy_bytes(a, (2, 0)),
        "f8_v3.npy": npy_bytes(a, (3, 0)),
        "f4.npy": npy_bytes(a.astype("<f4")),
        "i8.npy": npy_bytes(np.array([[1, 2, 3], [2, 5, 6]], dtype="<i8")),
        "i4_fortran.npy": npy_bytes(np.asfortranarray(np.array([[1, 2], [3, 4]], dtype="<i4"))),
        "big_endian.npy": npy_bytes(a.astype(">f8")),
        "one_d.npy": npy_bytes(np.arange(4.0)),
        "three_d.npy": npy_bytes(np.zeros((2, 2, 2))),
        "one_column.npy": npy_bytes(np.arange(3.0).reshape(3, 1)),
        "u1.npy": npy_bytes(np.zeros((2, 2), dtype="u1")),
    }
    nan = a.copy()
    nan[1, 1] = math.nan
    out["nan.npy"] = npy_bytes(nan)
    back = a.copy()
    back[2, 0] = 0.0
    out["time_back.npy"] = npy_bytes(back)
    good = out["f8.npy"]
    out["truncated.npy"] = good[:-8]
    out["extra_byte.npy"] = good + b"\0"
    out["forged_shape.npy"] = forge(good, b"(3, 3)", b"(4611686018427387904, 3)")
    out["fortran_true_c_data.npy"] = forge(good, b"False", b"True")
    out["header_only.npy"] = good[:10]
    return out


def npz_bytes(arrays: dict, compressed: bool) -> bytes:
    b = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(b, **arrays)
    return b.getvalue()


def npz_seeds() -> dict[str, bytes]:
    a = sample_array()
    two = {"demo01": a, "demo02": a + [1.0, 0.0, 0.0]}
    out = {
        "stored.npz": npz_bytes(two, False),
        "deflate.npz": npz_bytes(two, True),
        "one_f4.npz": npz_bytes({"a": a.astype("<f4")}, True),
    }
    stored = out["stored.npz"]
    out["truncated.npz"] = stored[: len(stored) // 2]
    bad_crc = bytearray(stored)
    bad_crc[14] ^= 0xFF  # the first local header's CRC (and a mismatch with the directory)
    out["bad_crc.npz"] = bytes(bad_crc)
    # A member that is not .npy, and a zip64 archive written by zipfile.
    b = io.BytesIO()
    with zipfile.ZipFile(b, "w") as z:
        z.writestr("notes.txt", "hello")
    out["not_npy_member.npz"] = b.getvalue()
    b = io.BytesIO()
    with zipfile.ZipFile(b, "w", compression=zipfile.ZIP_DEFLATED) as z:
        with z.open("x.npy", "w", force_zip64=True) as f:
            f.write(npy_bytes(a))
    out["zip64.npz"] = b.getvalue()
    return out


# ---- frames: specs (one a line, selector byte even) and points files (selector odd) -------------

SPECS = [
    "start", "end:5", "object=0.1,0.2", "object=@object", "object=@",
    "start:1\nobject=0.3,0.4\nend:1", "target=@target:towards=@object",
    "hand=@hand:towards=@elbow:q=@q", "hand=0.2,0.2,0.2:q=0,0,0,1", "strat", "end:0",
    "x=1,2:towards=1,2", "a=@p3:towards=@elbow", "start:3\nend:3\ndustpan=0.5,-0.5:towards=0.6,-0.4",
]
POINTS = [
    {"a": {"object": [0.3, 0.4]}, "b": {"object": [0.5, 0.1]}},
    {"demo01": {"hand": [0.1, 0.2, 0.3], "elbow": [0.0, 0.1, 0.5], "q": [0, 0, 0, 1]}},
    {"a": {"object": [1e308, 0]}},
    {"a": {}},
    {"a": {"object": []}},
]


def frames_seeds() -> dict[str, bytes]:
    out = {}
    for k, s in enumerate(SPECS):
        out[f"spec{k:02d}"] = b"\x00" + s.encode()
    for k, p in enumerate(POINTS):
        out[f"points{k:02d}"] = b"\x01" + json.dumps(p).encode()
    out["points_bad_json"] = b"\x01" + b'{"a": {"object": [0.3, '
    out["points_nan"] = b"\x01" + b'{"a": {"object": [NaN, 1]}}'
    return out


# ---- studio: bodies of tests/studio/test_studio_api.py, small ----------------------------------

ROUTES = ["info", "demonstration", "fit", "reproduce", "evaluate", "add", "batch", "cancel",
          "nothing", "control"]


def studio_seeds(tool: str) -> dict[str, bytes]:
    out = {}

    def body(route: str, name: str, b) -> None:
        raw = b if isinstance(b, bytes) else json.dumps(b, separators=(",", ":")).encode()
        out[f"{route}_{name}"] = bytes([ROUTES.index(route)]) + raw

    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        subprocess.run([tool, "generate", "sweeping", "-o", str(d / "g.json")], check=True)
        gen = json.loads((d / "g.json").read_text())
        # Four demonstrations of 20 samples (every 10th of the generated 200), numbers to 6
        # digits (the frames' A stay invertible), so that the bodies stay small.
        small = dict(gen)
        small["demos"] = []
        for demo in gen["demos"][:4]:
            e = dict(demo)
            t = demo["t"] if isinstance(demo["t"], list) else [
                demo["t"]["t0"] + (demo["t"]["t1"] - demo["t"]["t0"]) * k / (demo["t"]["T"] - 1)
                for k in range(demo["t"]["T"])]
            e["t"] = [round(x, 6) for x in t[::10]]
            e["y"] = [[round(v, 6) for v in y] for y in demo["y"][::10]]
            e["frames"] = [{"A": [[round(v, 6) for v in row] for row in f["A"]],
                            "b": [round(v, 6) for v in f["b"]]} for f in demo["frames"]]
            small["demos"].append(e)
        learn = dict(small, demos=small["demos"][:3])
        new = dict(small, demos=small["demos"][3:])
        (d / "learn.json").write_text(json.dumps(learn))
        subprocess.run([tool, "fit", str(d / "learn.json"), "-k", "3", "-o", str(d / "s.json"),
                        "-q"], check=True)
        skill = json.loads((d / "s.json").read_text())
    stroke = [[10.0 * k, round(y[0], 5), round(y[1], 5)]
              for k, y in enumerate(gen["demos"][0]["y"][::5])]
    body("info", "plain", b"")
    body("demonstration", "stroke",
         {"name": "d1", "stroke": stroke, "object": gen["demos"][0]["frames"][1]["b"],
          "samples": 50})
    a0, a1 = (-0.8, -0.3), (0.6, 0.1)
    line = [[20.0 * k, a0[0] + (a1[0] - a0[0]) * k / 9, a0[1] + (a1[1] - a0[1]) * k / 9]
            for k in range(10)]
    body("demonstration", "line", {"name": "line", "stroke": line, "object": [0, 0.2],
                                   "samples": 20})
    body("demonstration", "paused",
         {"name": "l", "samples": 30, "object": [0, 0],
          "stroke": [[0.0, -0.5, 0.0], [100.0, -0.5, 0.0]] +
                    [[200 + 10.0 * k, -0.5 + 0.1 * k, 0.0] for k in range(8)] +
                    [[400.0, 0.2, 0.0], [900.0, 0.2, 0.0]]})
    body("demonstration", "goes_back",
         {"name": "a", "object": [0, 0], "stroke": [[5, 0, 0], [4, 1, 1], [6, 2, 2], [7, 3, 3]]})
    body("demonstration", "overflow", b'{"name": "a", "object": [0, 0], "stroke": [[0, 1e999, 0]]}')
    body("fit", "k3", {"demonstrations": learn, "k": 3, "reg": 1e-4})
    body("fit", "k1", {"demonstrations": new, "k": 1})
    body("fit", "malformed", b"{not json")
    body("fit", "not_object", b"[1, 2]")
    body("fit", "k_too_large", {"demonstrations": new, "k": 1000})
    markers = {"start": {"at": gen["demos"][0]["frames"][0]["b"], "angle": 0.3},
               "object": {"at": gen["demos"][0]["frames"][1]["b"]},
               "dustpan": {"at": gen["demos"][0]["frames"][2]["b"], "angle": -2.0}}
    body("reproduce", "markers", {"skill": skill, "markers": markers, "samples": 20})
    body("reproduce", "frames", {"skill": skill, "frames": small["demos"][3]["frames"],
                                 "samples": 10, "smooth": 3})
    body("reproduce", "bad_skill", b'{"skill": {"format": "tpgmm.skill"}, "markers": {}}')
    body("control", "markers", {"skill": skill, "markers": markers, "samples": 20})
    body("control", "order3_components", {"skill": skill, "frames": small["demos"][3]["frames"],
                                          "samples": 10, "order": 3, "target": "components",
                                          "r": 0.01})
    body("control", "from_k0", {"skill": skill, "markers": markers, "samples": 20, "k0": 7,
                                "x0": [0.1, -0.2, 0.0, 0.5]})
    body("control", "bad_r", {"skill": skill, "markers": markers, "samples": 20, "r": 0})
    body("evaluate", "new", {"skill": skill, "demonstrations": new})
    body("evaluate", "smooth", {"skill": skill, "demonstrations": learn, "smooth": 2})
    for method in ["generative", "addition", "direct", "stats"]:
        body("add", method, {"skill": skill, "demonstrations": new, "method": method})
    body("add", "grow", {"skill": skill, "demonstrations": new, "method": "addition",
                         "options": {"grow": True, "max_evaluations": 50}, "job": "j"})
    body("add", "neldermead", {"skill": skill, "demonstrations": new, "method": "addition",
                               "options": {"optimizer": "neldermead", "max_evaluations": 100,
                                           "ftol_rel": 0, "xtol_rel": 0}})
    body("add", "bad_option", {"skill": skill, "demonstrations": new, "method": "direct",
                               "options": {"nope": 1}})
    body("batch", "all", {"skill": skill, "demonstrations": new})
    body("cancel", "job", {"job": "long-one"})
    body("nothing", "empty", b"{}")
    return out


def main() -> None:
    if len(sys.argv) > 2:
        sys.exit("usage: /usr/bin/python3 fuzz/make_seeds.py [TOOL]")
    for name, text in CSV.items():
        put("csv", name, text)
    put("csv", "pbdlib_two.csv", pbdlib_csv())
    for name, b in npy_seeds().items():
        put("npy", name, b)
    for name, b in npz_seeds().items():
        put("npz", name, b)
    for name, b in frames_seeds().items():
        put("frames", name, b)
    if len(sys.argv) == 2:
        for name, b in studio_seeds(sys.argv[1]).items():
            put("studio", name, b)


if __name__ == "__main__":
    main()
