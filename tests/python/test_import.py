"""Data in from Python: real .npy / .npz files written by numpy, CSV, frames from specs, situations.

- numpy's own np.save / np.savez / np.savez_compressed files (float64, float32, int64, int32,
  Fortran order) read back exactly by read_trajectories and import_demonstrations;
- frames from specs against Appendix A computed here with numpy (v1 = unit(p2 - p1),
  A = [v1, v1 turned by +90 degrees], b = p1), tolerance 1e-15;
- the same demonstrations through `tpgmm import` and through import_demonstrations;
- situations: load_situations reads a file without y (and what `tpgmm import --situations`
  writes), load_demonstrations refuses it naming the field, reproduce from a situation equals
  reproduce from the demonstration bit for bit;
- bad input raises tpgmm.InvalidInput (a ValueError) naming the file / row / column.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import tpgmm


def a1(p1, p2):
    """Appendix A.1 in 2-D: A = [v1, v1 turned by +90 degrees], b = p1."""
    p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
    v = (p2 - p1) / np.linalg.norm(p2 - p1)
    return np.array([[v[0], -v[1]], [v[1], v[0]]]), p1


def trajectory(T=12, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.1, 2.0, T)
    y = np.column_stack([np.cumsum(rng.uniform(0.05, 0.2, T)), np.sin(t) + 0.1 * rng.normal(size=T)])
    return t, y


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


# ---- NumPy files written by numpy ------------------------------------------------------------------


@pytest.mark.parametrize("dtype", ["<f8", "<f4", "<i8", "<i4"])
@pytest.mark.parametrize("order", ["C", "F"])
def test_npy_written_by_numpy(tmp_path, dtype, order):
    t, y = trajectory()
    a = np.column_stack([t * 10, y * 100]).astype(dtype)
    a = np.asfortranarray(a) if order == "F" else np.ascontiguousarray(a)
    path = tmp_path / "reach.npy"
    np.save(path, a)
    [(name, tt, yy)] = tpgmm.read_trajectories(path)
    assert name == "reach"
    expected = a.astype(np.float64)
    np.testing.assert_array_equal(bits(tt), bits(expected[:, 0]))
    np.testing.assert_array_equal(bits(yy), bits(expected[:, 1:]))


@pytest.mark.parametrize("save", [np.savez, np.savez_compressed], ids=["savez", "savez_compressed"])
def test_npz_written_by_numpy(tmp_path, save):
    arrays = {}
    for k, key in enumerate(["zeta", "alpha", "mid"]):
        t, y = trajectory(T=30 + k, seed=k)
        arrays[key] = np.column_stack([t, y])
    path = tmp_path / "demos.npz"
    save(path, **arrays)
    got = tpgmm.read_trajectories(path)
    assert [g[0] for g in got] == ["zeta", "alpha", "mid"]  # archive order
    for name, t, y in got:
        np.testing.assert_array_equal(bits(t), bits(arrays[name][:, 0]))
        np.testing.assert_array_equal(bits(y), bits(arrays[name][:, 1:]))


def test_csv_and_numpy_through_import_and_the_tool_agree(tmp_path, cli):
    t, y = trajectory(T=20)
    csv = tmp_path / "a.csv"
    csv.write_text("t,x,y\n" + "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in zip(t, *y.T)))
    np.save(tmp_path / "b.npy", np.column_stack([t, y * 2]))
    points = {"a": {"object": [0.1, 0.2]}, "b": {"object": [0.3, -0.4]}}
    (tmp_path / "pts.json").write_text(json.dumps(points))
    specs = ["start", "object=@", "end:5", "fixed=1,2:towards=1.5,1.5"]
    demos = tpgmm.import_demonstrations([csv, tmp_path / "b.npy"], frames=specs,
                                        points=tmp_path / "pts.json")
    assert [d.name for d in demos] == ["a", "b"]
    np.testing.assert_array_equal(bits(demos[0].y), bits(y))  # repr() round-trips
    np.testing.assert_array_equal(bits(demos[1].y), bits(y * 2))
    for d, scale in zip(demos, [1, 2]):
        yy = y * scale
        want = [a1(yy[0], yy[3]), (np.eye(2), np.array(points[d.name]["object"])),
                a1(yy[-1], yy[-6]), a1([1, 2], [1.5, 1.5])]
        assert len(d.frames) == 4
        for f, (A, b) in zip(d.frames, want):
            np.testing.assert_allclose(f.A, A, rtol=0, atol=1e-15)
            np.testing.assert_allclose(f.b, b, rtol=0, atol=1e-15)
    # The same with points as a dict, and the tool writes the same demonstrations.
    again = tpgmm.import_demonstrations([csv, tmp_path / "b.npy"], frames=specs, points=points)
    out = tmp_path / "demos.json"
    cli("import", csv, tmp_path / "b.npy", *sum((["--frame", s] for s in specs), []),
        "--points", tmp_path / "pts.json", "-o", out)
    assert tpgmm.demonstrations_to_json(again) == out.read_text()
    assert tpgmm.demonstrations_to_json(demos) == out.read_text()


def test_frames_file_and_demonstrations_file_as_frames(tmp_path, tpgmm01):
    demos = tpgmm.load_demonstrations(tpgmm01 / "demos.json")
    paths = []
    for d in demos:
        p = tmp_path / f"{d.name}.npy"
        np.save(p, np.column_stack([d.t, d.y]))
        paths.append(p)
    back = tpgmm.import_demonstrations(paths, frames_file=tpgmm01 / "demos.json")
    assert tpgmm.demonstrations_to_json(back) == tpgmm.demonstrations_to_json(demos)


# ---- arrays ---------------------------------------------------------------------------------------


def test_demonstration_from_arrays_and_frames_from_specs():
    t, y = trajectory(T=10)
    frames = tpgmm.frames_from_specs(["start:2", "box=@:towards=@lid"], y,
                                     points={"box": [0, 0], "lid": [0, 1]})
    A, b = a1(y[0], y[2])
    np.testing.assert_allclose(frames[0].A, A, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(frames[0].b, b)
    np.testing.assert_allclose(frames[1].A, [[0, -1], [1, 0]], rtol=0, atol=1e-15)
    d = tpgmm.demonstration_from_arrays("d1", t, y, ["end", tpgmm.Frame(np.eye(2), [5, 6]),
                                                     (2 * np.eye(2), [1, 1])])
    assert (d.T, d.D, d.P) == (10, 2, 3)
    A, b = a1(y[-1], y[-4])
    np.testing.assert_allclose(d.frames[0].A, A, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(d.frames[1].b, [5, 6])
    np.testing.assert_array_equal(d.frames[2].A, 2 * np.eye(2))
    with pytest.raises(ValueError, match=r"demo 'd1': frame 1 \(start:20\): needs at least 21"):
        tpgmm.demonstration_from_arrays("d1", t, y, ["start:20"])
    with pytest.raises(ValueError, match=r"--frame 'strat'"):
        tpgmm.frames_from_specs(["strat"], y)
    with pytest.raises(ValueError, match=r"no point 'lid'"):
        tpgmm.frames_from_specs(["box=@:towards=@lid"], y, points={"box": [0, 0]})


# ---- situations -----------------------------------------------------------------------------------


def test_situations(tmp_path, tpgmm01, cli):
    src = json.loads((tpgmm01 / "demos.json").read_text())
    for d in src["demos"]:
        del d["y"]
    sit = tmp_path / "sit.json"
    sit.write_text(json.dumps(src))
    with pytest.raises(ValueError, match=r"demo 'demo01': no \"y\" \(a situations file"):
        tpgmm.load_demonstrations(sit)
    situations = tpgmm.load_situations(sit)
    demos = tpgmm.load_demonstrations(tpgmm01 / "demos.json")
    assert [s.name for s in situations] == [d.name for d in demos]
    skill = tpgmm.fit(demos, K=3)
    for s, d in zip(situations, demos):
        assert (s.T, s.D, s.P) == (d.T, d.D, d.P)
        m1, s1 = tpgmm.reproduce(skill, s.frames, s.t)
        m2, s2 = tpgmm.reproduce(skill, d.frames, d.t)
        np.testing.assert_array_equal(bits(m1), bits(m2))
        np.testing.assert_array_equal(bits(s1), bits(s2))
    # Written from points, by Python and by the tool: the same file.
    made = tpgmm.make_situations("0.01:2:50", frames=["start=-0.8,-0.2:towards=-0.7,-0.1",
                                                      "object=0.1,0.3"], name="new1")
    assert len(made) == 1 and made[0].name == "new1"
    np.testing.assert_array_equal(made[0].t, 0.01 + (2 - 0.01) * np.arange(50) / 49)
    A, b = a1([-0.8, -0.2], [-0.7, -0.1])
    np.testing.assert_allclose(made[0].frames[0].A, A, rtol=0, atol=1e-15)
    out = tmp_path / "new.json"
    cli("import", "--situations", "--t", "0.01:2:50", "--name", "new1",
        "--frame", "start=-0.8,-0.2:towards=-0.7,-0.1", "--frame", "object=0.1,0.3", "-o", out)
    tpgmm.save_situations(tmp_path / "py.json", made)
    assert (tmp_path / "py.json").read_text() == out.read_text()
    assert tpgmm.situation_of(demos[0]).name == "demo01"
    with pytest.raises(ValueError, match=r"a situation has no trajectory"):
        tpgmm.make_situations([0.0, 1.0], frames=["start"])


# ---- bad input ------------------------------------------------------------------------------------


def test_bad_files_name_file_row_and_column(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("t,x,y\n0.1,1,2\n0.2,abc,3\n")
    with pytest.raises(tpgmm.InvalidInput, match=r"bad\.csv: line 3, column 'x': 'abc' is not"):
        tpgmm.read_trajectories(p)
    q = tmp_path / "big.npy"
    np.save(q, np.arange(12, dtype=">f8").reshape(4, 3))
    with pytest.raises(ValueError, match=r"big\.npy: big-endian dtype '>f8'"):
        tpgmm.read_trajectories(q)
    o = tmp_path / "obj.npy"
    np.save(o, np.array([[1, "a"]], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match=r"obj\.npy: object dtype"):
        tpgmm.read_trajectories(o)
    v = tmp_path / "vec.npy"
    np.save(v, np.arange(5.0))
    with pytest.raises(ValueError, match=r"vec\.npy: shape \(5,\) has 1 dimensions"):
        tpgmm.read_trajectories(v)
    a = np.column_stack([np.linspace(0, 1, 5), np.ones(5)])
    a[3, 1] = np.nan
    n = tmp_path / "nan.npz"
    np.savez_compressed(n, first=a)
    with pytest.raises(ValueError, match=r"nan\.npz: array 'first': row 4, column 2 \(y\[1\]\)"):
        tpgmm.read_trajectories(n)
    tr = tmp_path / "trunc.npz"
    np.savez(tr, x=np.ones((50, 3)))
    tr.write_bytes(tr.read_bytes()[:-100])
    with pytest.raises(ValueError, match=r"trunc\.npz: truncated or corrupted zip archive"):
        tpgmm.read_trajectories(tr)
