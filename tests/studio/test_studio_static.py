"""One binary serves its page from anywhere (docs/STUDIO.md, "Where the page comes from").

- The tool copied alone into an empty temporary folder serves the studio from there, and every
  file it serves is byte for byte the file of studio/ (so the compiled-in copy is the current
  one), with the same content types and headers as before.
- `--static DIR` serves DIR instead (a modified index.html, a file only DIR has; a file of the
  compiled-in page that DIR lacks is 404); a missing DIR, a file, a folder without index.html or
  with index.html as a symbolic link are one line and exit 2 before anything is bound.
- Under --static nothing outside DIR is reachable: `..` plain and percent-encoded (once and
  twice), absolute paths, a symbolic link to a file outside, subfolders, hidden files: 400/403/404
  and never the outside file's bytes.
- The page is ES modules: index.html loads its entry with <script type="module">, and every
  module the page imports (followed from the entry, import by import) is served, from the
  compiled-in copy and from --static, with a JavaScript content type (browsers refuse a module
  script of another type), byte for byte the file of studio/; every .js file of studio/ is one
  of them.
- The figure scripts are found by a copied tool too (the source tree recorded at configure time),
  and a copy whose recorded source tree is gone names every place it looked in.

Run by ctest (tests/CMakeLists.txt, `studio_static`) with TPGMM_CLI = the tool; by hand:
    TPGMM_CLI=build/tpgmm /usr/bin/python3 -m pytest -q tests/studio/test_studio_static.py
"""

from __future__ import annotations

import http.client
import os
import posixpath
import re
import shutil
import signal
import socket
import subprocess
from pathlib import Path
from urllib.parse import urlparse

import pytest

TOOL = str(Path(os.environ.get("TPGMM_CLI", "build/tpgmm")).resolve())
REPO = Path(__file__).resolve().parents[2]
STUDIO = REPO / "studio"
TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
         ".css": "text/css; charset=utf-8"}


def copied_tool(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    tool = folder / "tpgmm"
    shutil.copy2(TOOL, tool)
    return tool


def start(tool, *args, cwd=None):
    proc = subprocess.Popen([str(tool), "studio", "--port", "0", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=cwd)
    line = proc.stdout.readline().decode()
    assert line.startswith("tpgmm studio: http://"), line + proc.stderr.read().decode()
    u = urlparse(line.split(": ", 1)[1].strip())
    return proc, (u.hostname, u.port), proc.stderr.readline().decode()


def stop(proc):
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 0


def get(server, path):
    conn = http.client.HTTPConnection(*server, timeout=10)
    conn.request("GET", path)
    res = conn.getresponse()
    body = res.read()
    conn.close()
    return res.status, dict(res.getheaders()), body


def raw_get(server, target: str):
    """GET with the target sent byte for byte (no client-side normalisation of '..')."""
    host, port = server
    with socket.create_connection((host, port), timeout=10) as s:
        s.sendall(f"GET {target} HTTP/1.1\r\nHost: {host}:{port}\r\nConnection: close\r\n\r\n"
                  .encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), body


def page_files():
    return sorted(p for p in STUDIO.iterdir() if p.is_file() and not p.name.startswith("."))


def test_a_copied_binary_serves_the_current_page(tmp_path):
    tool = copied_tool(tmp_path / "alone")
    assert sorted(p.name for p in tool.parent.iterdir()) == ["tpgmm"]
    proc, server, serving = start(tool, cwd=tool.parent)
    try:
        assert "compiled into this tpgmm" in serving, serving
        files = page_files()
        assert {"index.html", "studio.js", "studio.css"} <= {p.name for p in files}
        for path, file in [("/", STUDIO / "index.html")] + [("/" + p.name, p) for p in files]:
            status, headers, body = get(server, path)
            assert status == 200, path
            assert body == file.read_bytes(), f"{path} is not studio/{file.name}: rebuild the tool"
            assert headers["Content-Type"] == TYPES[file.suffix], (path, headers)
            assert headers["Cache-Control"] == "no-cache"
        assert get(server, "/nothing.js")[0] == 404
        # the API answers from the copy too
        status, _, body = get(server, "/api/info")
        assert status == 200 and b'"techniques"' in body
    finally:
        stop(proc)


def test_the_access_checks_hold_for_the_compiled_page(tmp_path):
    tool = copied_tool(tmp_path / "alone")
    proc, server, _ = start(tool)
    try:
        host, port = server
        with socket.create_connection(server, timeout=10) as s:
            s.sendall(f"GET /studio.js HTTP/1.1\r\nHost: evil.example:{port}\r\n"
                      "Connection: close\r\n\r\n".encode())
            head = s.recv(4096).decode(errors="replace")
        assert head.split()[1] == "403", head
    finally:
        stop(proc)


@pytest.fixture
def site(tmp_path):
    """A --static folder: studio/ copied, index.html changed, one file only it has; beside it a
    file that must stay out of reach."""
    root = tmp_path / "site"
    shutil.copytree(STUDIO, root)
    index = (root / "index.html").read_bytes()
    (root / "index.html").write_bytes(index.replace(b"</body>", b"<!-- from --static -->\n</body>"))
    (root / "extra.js").write_bytes(b"// only in the folder\n")
    (root / "studio.css").unlink()
    (tmp_path / "secret.txt").write_bytes(b"SECRET-OUTSIDE-THE-FOLDER\n")
    (root / "link.js").symlink_to(tmp_path / "secret.txt")
    (root / "inside-link.js").symlink_to(root / "extra.js")
    (root / ".hidden.js").write_bytes(b"SECRET-HIDDEN\n")
    (root / "sub").mkdir()
    (root / "sub" / "inner.js").write_bytes(b"SECRET-SUBFOLDER\n")
    return root


def test_static_serves_the_folder(site):
    proc, server, serving = start(TOOL, "--static", site)
    try:
        assert f"the page in {site}" in serving, serving
        for path in ("/", "/index.html"):
            status, headers, body = get(server, path)
            assert status == 200 and b"<!-- from --static -->" in body, path
            assert body == (site / "index.html").read_bytes()
            assert headers["Content-Type"] == TYPES[".html"]
            assert headers["Cache-Control"] == "no-cache"
        status, headers, body = get(server, "/studio.js")
        assert status == 200 and body == (site / "studio.js").read_bytes()
        assert headers["Content-Type"] == TYPES[".js"]
        assert get(server, "/extra.js")[2] == b"// only in the folder\n"
        # not taken from the compiled-in copy
        assert get(server, "/studio.css")[0] == 404
        # edited while it runs: the next request has the new bytes (no rebuild, no restart)
        (site / "extra.js").write_bytes(b"// edited\n")
        assert get(server, "/extra.js")[2] == b"// edited\n"
    finally:
        stop(proc)


def make_bad_folders(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    linked = tmp_path / "linked"
    linked.mkdir()
    (linked / "index.html").symlink_to(STUDIO / "index.html")
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    return [(tmp_path / "missing", "is not a directory"), (a_file, "is not a directory"),
            (empty, "holds no index.html"), (linked, "holds no index.html")]


def test_static_refuses_a_folder_without_the_page(tmp_path):
    for folder, words in make_bad_folders(tmp_path):
        r = subprocess.run([TOOL, "studio", "--port", "0", "--static", str(folder)],
                           capture_output=True, text=True, timeout=20)
        assert r.returncode == 2, (folder, r.returncode, r.stderr)
        assert r.stdout == "", r.stdout
        lines = r.stderr.splitlines()
        assert len(lines) == 1 and "--static" in lines[0] and str(folder) in lines[0], r.stderr
        assert words in lines[0], r.stderr


@pytest.mark.parametrize("target", [
    "/../secret.txt", "/..%2fsecret.txt", "/%2e%2e/secret.txt", "/%2e%2e%2fsecret.txt",
    "/%2E%2E%2Fsecret.txt", "/%252e%252e%252fsecret.txt", "/site/../secret.txt",
    "/./../secret.txt", "/..", "/%2e%2e", "/link.js", "/inside-link.js", "/.hidden.js",
    "/sub/inner.js", "/sub%2finner.js", "//etc/passwd", "/%2fetc%2fpasswd", "/etc/passwd",
    "/..%5csecret.txt", "/index.html/../../secret.txt", "/%00index.html"])
def test_static_keeps_to_its_folder(site, target):
    proc, server, _ = start(TOOL, "--static", site)
    try:
        status, body = raw_get(server, target)
        assert status in (400, 403, 404), (target, status, body[:200])
        assert b"SECRET" not in body and b"root:" not in body, (target, body[:200])
        # the server still answers afterwards
        assert get(server, "/")[0] == 200
    finally:
        stop(proc)


# --- the page's ES modules -----------------------------------------------------------------------

MODULE_SCRIPT = re.compile(r"""<script\b([^>]*)>""", re.I)
# A line that begins `import ... from 'x'`, `export ... from 'x'` or `import 'x'`; `import('x')`.
IMPORT = re.compile(r"""^\s*(?:import|export)\b[^'";]*?\bfrom\s*(['"])(.+?)\1"""
                    r"""|^\s*import\s*(['"])(.+?)\3"""
                    r"""|\bimport\s*\(\s*(['"])(.+?)\5\s*\)""", re.M)


def served_modules(server):
    """Every module the page served by `server` loads: the src of index.html's module scripts
    and, from each module as served, the modules it imports. {path: (status, headers, body)}."""
    status, _, index = get(server, "/")
    assert status == 200
    scripts = [dict(re.findall(r"""(\w+)\s*=\s*["']([^"']*)["']""", attrs))
               for attrs in MODULE_SCRIPT.findall(index.decode())]
    assert scripts, "index.html loads no script"
    assert all(a.get("type") == "module" and a.get("src") for a in scripts), scripts
    pending = [posixpath.normpath("/" + a["src"]) for a in scripts]
    seen = {}
    while pending:
        path = pending.pop()
        if path in seen:
            continue
        seen[path] = answer = get(server, path)
        assert answer[0] == 200, (path, answer[0], answer[2][:200])
        for m in IMPORT.finditer(answer[2].decode()):
            spec = m.group(2) or m.group(4) or m.group(6)
            # relative and plain (the server serves no subfolder): './name.js'
            assert re.fullmatch(r"\./[A-Za-z0-9_][A-Za-z0-9._-]*\.m?js", spec), (path, spec)
            pending.append(posixpath.normpath(posixpath.join(posixpath.dirname(path), spec)))
    return seen


def check_modules(modules, folder: Path):
    for path, (status, headers, body) in modules.items():
        assert headers["Content-Type"] == "text/javascript; charset=utf-8", (path, headers)
        assert headers["Cache-Control"] == "no-cache"
        assert body == (folder / path.lstrip("/")).read_bytes(), f"{path} is not {folder}{path}"
    # the page uses every module it carries
    assert sorted(modules) == sorted("/" + p.name for p in page_files() if p.suffix == ".js")


def test_the_modules_the_page_imports_are_served_as_javascript(tmp_path):
    tool = copied_tool(tmp_path / "alone")
    proc, server, serving = start(tool, cwd=tool.parent)
    try:
        assert "compiled into this tpgmm" in serving, serving
        modules = served_modules(server)
        assert len(modules) > 1 and "/studio.js" in modules, sorted(modules)
        check_modules(modules, STUDIO)
    finally:
        stop(proc)
    root = tmp_path / "site"
    shutil.copytree(STUDIO, root)
    proc, server, serving = start(TOOL, "--static", root)
    try:
        assert f"the page in {root}" in serving, serving
        check_modules(served_modules(server), root)
    finally:
        stop(proc)


# --- the figure scripts from a copied tool -------------------------------------------------------


def run(tool, cwd, *args, ok=True):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TPGMM_CLI")}
    r = subprocess.run([str(tool), *map(str, args)], cwd=cwd, env=env, capture_output=True,
                       text=True, timeout=300)
    if ok:
        assert r.returncode == 0, f"tpgmm {' '.join(map(str, args))}: {r.stderr}"
    return r


@pytest.fixture(scope="module")
def skill_files(tmp_path_factory):
    work = tmp_path_factory.mktemp("skill")
    run(TOOL, work, "generate", "sweeping", "-o", "sw.json", "-q")
    run(TOOL, work, "fit", "sw.json", "-k", 4, "-o", "skill.json")
    return work


def is_png(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 10000 and \
        path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_copied_tool_finds_its_figure_scripts(tmp_path, skill_files):
    tool = copied_tool(tmp_path / "elsewhere" / "bin")
    work = tmp_path / "work"
    work.mkdir()
    run(tool, work, "plot", skill_files / "skill.json", skill_files / "sw.json", "-o", "skill.png")
    assert is_png(work / "skill.png")
    r = run(tool, work, "experiment", "sweeping", "--out", "out")
    # nothing beside the copy: the script of the source tree recorded at configure time
    assert str(REPO / "experiments" / "plot.py") in r.stderr, r.stderr
    assert is_png(work / "out" / "figures" / "sweeping_reproduction.png")


def test_the_message_names_every_place_looked_in(tmp_path, skill_files):
    """A copy whose recorded source tree does not exist (its path overwritten in the binary with
    one of the same length) finds no script and says where it looked."""
    tool = copied_tool(tmp_path / "elsewhere" / "bin")
    data = tool.read_bytes()
    source = str(REPO).encode()
    assert source in data
    gone = "/" + "q" * (len(source) - 1)
    assert not Path(gone).exists()
    tool.write_bytes(data.replace(source, gone.encode()))
    work = tmp_path / "work"
    work.mkdir()
    places = [tool.parent / "experiments", tool.parent / "share" / "tpgmm" / "experiments",
              tool.parent.parent / "experiments", Path(gone) / "experiments"]

    r = run(tool, work, "plot", skill_files / "skill.json", "-o", "x.png", ok=False)
    assert r.returncode == 1 and len(r.stderr.splitlines()) == 1, r.stderr
    assert "plot_skill.py was not found in any of" in r.stderr, r.stderr
    for p in places:
        assert str(p / "plot_skill.py") in r.stderr, (p, r.stderr)
    assert not (work / "x.png").exists()

    r = run(tool, work, "experiment", "sweeping", "--out", "out")
    lines = [line for line in r.stderr.splitlines() if "plot.py" in line]
    assert len(lines) == 1 and "was not found in any of" in lines[0], r.stderr
    for p in places:
        assert str(p / "plot.py") in lines[0], (p, lines[0])
    assert (work / "out" / "sweeping.json").is_file()
