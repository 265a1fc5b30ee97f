"""Who may talk to the studio (docs/STUDIO.md, "Who can reach the studio"), against a running
`tpgmm studio`: requests a foreign web page can make (DNS rebinding: a foreign Host; cross-site
requests: a foreign Origin or Referer, a text/plain body) are refused with their status and one
line, and change nothing in --dir; the page's own requests (same Host, same Origin, JSON) work;
off loopback every request needs the token, which the first line's URL carries and a cookie
then keeps.

Every request here is sent byte for byte over a socket (no client library adds or fixes headers),
so what is tested is exactly what a browser could send.

Run by ctest (tests/CMakeLists.txt) with TPGMM_CLI = the tool; by hand:
    TPGMM_CLI=build/tpgmm python3 -m pytest -q tests/studio/test_studio_access.py
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
from pathlib import Path
from urllib.parse import urlparse

import pytest

from test_studio_api import TOOL, start_studio, stop

SKILL_LIKE = {"format": "tpgmm.demonstrations", "version": 1, "dim": 2, "frames": 1,
              "demos": [{"name": "d", "t": [0.0, 1.0, 2.0], "y": [[0, 0], [1, 1], [2, 2]],
                         "frames": [{"A": [[1, 0], [0, 1]], "b": [0, 0]}]}]}


def raw(port: int, method: str, target: str, headers: dict[str, str], body: bytes = b""):
    """One request on a fresh connection: (status, headers dict lower-cased, parsed body)."""
    lines = [f"{method} {target} HTTP/1.1"]
    lines += [f"{k}: {v}" for k, v in headers.items()]
    if body or method in ("POST", "PUT"):
        lines.append(f"Content-Length: {len(body)}")
    lines.append("Connection: close")
    # surrogateescape: a header given as "\udcff" goes out as the byte 0xff
    data = ("\r\n".join(lines) + "\r\n\r\n").encode("utf-8", "surrogateescape") + body
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(data)
        chunks = []
        while True:
            c = s.recv(65536)
            if not c:
                break
            chunks.append(c)
    reply = b"".join(chunks).decode(errors="replace")
    head, _, text = reply.partition("\r\n\r\n")
    status = int(head.split()[1])
    got = {}
    for line in head.split("\r\n")[1:]:
        k, _, v = line.partition(":")
        got.setdefault(k.strip().lower(), []).append(v.strip())
    try:
        return status, got, json.loads(text)
    except json.JSONDecodeError:
        return status, got, text


@pytest.fixture()
def loopback(tmp_path):
    proc, url = start_studio("--dir", str(tmp_path))
    yield urlparse(url).port, tmp_path
    assert stop(proc) == 0


def own(port: int, **more) -> dict[str, str]:
    return {"Host": f"127.0.0.1:{port}", **more}


JSON = "application/json"


def test_the_page_own_requests_work(loopback):
    port, d = loopback
    assert raw(port, "GET", "/", own(port))[0] == 200
    for origin_host in ("127.0.0.1", "localhost"):
        h = {"Host": f"{origin_host}:{port}", "Origin": f"http://{origin_host}:{port}",
             "Content-Type": "application/json; charset=utf-8"}
        status, _, a = raw(port, "POST", "/api/cancel", h, b'{"job": "none"}')
        assert status == 200 and a == {"cancelled": False}, a
    h = own(port, Origin=f"http://127.0.0.1:{port}", **{"Content-Type": JSON})
    status, _, a = raw(port, "PUT", "/api/files/ok.json", h, json.dumps(SKILL_LIKE).encode())
    assert status == 201, a
    assert (d / "ok.json").is_file()
    # IPv6 loopback literal and a Referer of the page itself are the studio's own too.
    assert raw(port, "GET", "/api/files", {"Host": f"[::1]:{port}"})[0] == 200
    h = own(port, Referer=f"http://127.0.0.1:{port}/", **{"Content-Type": JSON})
    assert raw(port, "POST", "/api/cancel", h, b'{"job": "none"}')[0] == 200


@pytest.mark.parametrize("host", ["evil.example.com:{port}", "evil.example.com", "127.0.0.1:1",
                                  "localhost.evil.example.com:{port}", "127.0.0.1.nip.io:{port}",
                                  "", "[::1]x:{port}", "a b:{port}"])
def test_dns_rebinding_is_refused(loopback, host):
    port, d = loopback
    h = {"Host": host.format(port=port)} if host else {}
    status, got, a = raw(port, "GET", "/api/files", h)
    assert status == 403, a
    assert "Host" in a["error"] and len(a["error"].splitlines()) == 1, a
    assert got.get("connection") == ["close"]
    # The same page cannot write either: nothing appears in --dir.
    h2 = {**h, "Content-Type": JSON}
    status, _, a = raw(port, "PUT", "/api/files/rebound.json", h2, json.dumps(SKILL_LIKE).encode())
    assert status == 403, a
    assert list(d.iterdir()) == []
    assert raw(port, "GET", "/", h)[0] == 403  # the page itself neither


@pytest.mark.parametrize("header", [{"Origin": "http://evil.example.com"},
                                    {"Origin": "null"},
                                    {"Origin": "http://127.0.0.1:1"},
                                    {"Referer": "http://evil.example.com/page.html"},
                                    {"Origin": "http://evil.example.com",
                                     "Referer": "http://127.0.0.1:{port}/"}])
def test_cross_site_requests_are_refused(loopback, header):
    port, d = loopback
    h = own(port, **{k: v.format(port=port) for k, v in header.items()})
    # A "simple" request a foreign page sends without asking (text/plain, no preflight) and one
    # with the right type: both refused on their Origin/Referer, before the body is looked at.
    for ctype in ("text/plain", JSON):
        status, _, a = raw(port, "POST", "/api/fit", {**h, "Content-Type": ctype},
                           json.dumps({"demonstrations": SKILL_LIKE, "k": 1}).encode())
        assert status == 403, a
        assert ("Origin" in a["error"] or "Referer" in a["error"]), a
        status, _, a = raw(port, "PUT", "/api/files/csrf.json", {**h, "Content-Type": ctype},
                           json.dumps(SKILL_LIKE).encode())
        assert status == 403, a
    assert list(d.iterdir()) == []
    # Reading is left to the browser's same-origin policy: the studio never sends CORS headers.
    status, got, _ = raw(port, "GET", "/api/info", h)
    assert status == 200 and "access-control-allow-origin" not in got


@pytest.mark.parametrize("ctype", ["text/plain", "application/x-www-form-urlencoded",
                                   "multipart/form-data; boundary=x", None,
                                   "application/jsonx", "text/json"])
def test_api_bodies_must_be_json(loopback, ctype):
    port, d = loopback
    h = own(port) if ctype is None else own(port, **{"Content-Type": ctype})
    status, _, a = raw(port, "POST", "/api/cancel", h, b'{"job": "x"}')
    assert status == 415, a
    assert "application/json" in a["error"], a
    status, _, a = raw(port, "PUT", "/api/files/typed.json", h, json.dumps(SKILL_LIKE).encode())
    assert status == 415, a
    assert list(d.iterdir()) == []


def test_bytes_that_are_not_utf8_are_quoted_not_thrown(loopback):
    """A refusal or parse error quoting the request's own bytes (not UTF-8) is still one JSON line
    (found by fuzz_studio: the error answer's dump() threw on an invalid byte)."""
    port, d = loopback
    status, _, a = raw(port, "GET", "/api/files", {"Host": f"evil\udcff.example:{port}"})
    assert status == 403 and "Host" in a["error"] and "\ufffd" in a["error"], a
    status, _, a = raw(port, "POST", "/api/fit",
                       own(port, Origin="http://\udcfe\udcff", **{"Content-Type": JSON}), b"{}")
    assert status == 403 and "Origin" in a["error"], a
    status, _, a = raw(port, "POST", "/api/fit", own(port, **{"Content-Type": JSON}),
                       b'{"k": 3, "demonstrations": "\xd1\x27"}')
    assert status == 400 and isinstance(a, dict) and a["error"], a
    status, _, a = raw(port, "POST", "/api/fit", own(port, **{"Content-Type": JSON}),
                       b'{"k": 3, \xd1')
    assert status == 400 and isinstance(a, dict) and a["error"], a
    assert list(d.iterdir()) == []


def test_allow_host_names_another_host(tmp_path):
    proc, url = start_studio("--allow-host", "studio.lab.example", "--allow-host", ".proxy.example")
    port = urlparse(url).port
    try:
        for ok in ("studio.lab.example", f"studio.lab.example:{port}", "proxy.example:443",
                   "a.b.proxy.example"):
            assert raw(port, "GET", "/api/info", {"Host": ok})[0] == 200, ok
        for bad in ("lab.example", "xproxy.example", "studio.lab.example.evil.com"):
            assert raw(port, "GET", "/api/info", {"Host": bad})[0] == 403, bad
        h = {"Host": "studio.lab.example", "Origin": "https://studio.lab.example",
             "Content-Type": JSON}
        assert raw(port, "POST", "/api/cancel", h, b'{"job": "x"}')[0] == 200
        h["Origin"] = "https://evil.example"
        assert raw(port, "POST", "/api/cancel", h, b'{"job": "x"}')[0] == 403
    finally:
        assert stop(proc) == 0
    for bad in ("a/b", "http://x", "", "...", "x y"):
        r = subprocess.run([TOOL, "studio", "--port", "0", "--allow-host", bad],
                           capture_output=True, text=True, timeout=20)
        assert r.returncode == 2 and "--allow-host" in r.stderr, (bad, r.stderr)


def start_token_studio(*args, env=None):
    proc = subprocess.Popen([TOOL, "studio", "--port", "0", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    line = proc.stdout.readline()
    m = re.fullmatch(r"tpgmm studio: http://([^/]+):(\d+)/\?token=([A-Za-z0-9_-]+)\n", line)
    assert m, line + proc.stderr.read()
    return proc, int(m.group(2)), m.group(3)


def test_off_loopback_every_request_needs_the_token(tmp_path):
    # 0.0.0.0 is not loopback: the studio makes a token and prints it in the first line's URL.
    proc, port, token = start_token_studio("--host", "0.0.0.0", "--dir", str(tmp_path))
    try:
        assert re.fullmatch(r"[0-9a-f]{32}", token), token
        h = {"Host": f"127.0.0.1:{port}"}
        for target in ("/", "/api/info", "/api/files", "/studio.js", f"/?token={token[:-1]}x"):
            status, _, a = raw(port, "GET", target, h)
            assert status == 401, (target, a)
            assert "token" in a["error"] and len(a["error"].splitlines()) == 1
        status, _, a = raw(port, "PUT", "/api/files/no.json", {**h, "Content-Type": JSON},
                           json.dumps(SKILL_LIKE).encode())
        assert status == 401, a
        status, _, a = raw(port, "PUT", "/api/files/no.json",
                           {**h, "Content-Type": JSON, "Authorization": "Bearer " + "0" * 32},
                           json.dumps(SKILL_LIKE).encode())
        assert status == 401, a
        assert list(tmp_path.iterdir()) == []
        # The printed URL opens the page and sets the cookie the page's requests then carry.
        status, got, _ = raw(port, "GET", f"/?token={token}", h)
        assert status == 200
        cookie = got["set-cookie"][0]
        parts = [p.strip() for p in cookie.split(";")]
        assert parts[0] == f"tpgmm_studio_token={token}"
        assert "HttpOnly" in parts and "SameSite=Strict" in parts and "Path=/" in parts
        status, _, a = raw(port, "PUT", "/api/files/yes.json",
                           {**h, "Content-Type": JSON, "Cookie": f"other=1; {parts[0]}"},
                           json.dumps(SKILL_LIKE).encode())
        assert status == 201, a
        status, _, a = raw(port, "GET", "/api/files",
                           {**h, "Authorization": f"Bearer {token}"})
        assert status == 200 and [f["name"] for f in a["files"]] == ["yes.json"], a
        # The token does not excuse a foreign Host or Origin.
        status, _, a = raw(port, "GET", f"/api/files?token={token}",
                           {"Host": f"evil.example:{port}"})
        assert status == 403, a
        status, _, a = raw(port, "POST", f"/api/cancel?token={token}",
                           {**h, "Origin": "http://evil.example", "Content-Type": JSON},
                           b'{"job": "x"}')
        assert status == 403, a
    finally:
        assert stop(proc) == 0


def test_a_given_token_and_its_checks():
    token = "given-token_0123456789"
    proc, port, printed = start_token_studio("--token", token)  # loopback, token asked for
    try:
        assert printed == token
        h = {"Host": f"localhost:{port}"}
        assert raw(port, "GET", "/api/info", h)[0] == 401
        assert raw(port, "GET", f"/api/info?token={token}", h)[0] == 200
    finally:
        assert stop(proc) == 0
    env = {**os.environ, "TPGMM_STUDIO_TOKEN": token + "env"}
    proc, port, printed = start_token_studio(env=env)
    try:
        assert printed == token + "env"
        assert raw(port, "GET", "/api/info", {"Host": f"localhost:{port}"})[0] == 401
    finally:
        assert stop(proc) == 0
    for bad in ("short", "has space in it long enough", "x" * 257, "slash/not/allowed/here"):
        r = subprocess.run([TOOL, "studio", "--port", "0", "--token", bad],
                           capture_output=True, text=True, timeout=20)
        assert r.returncode == 2 and "--token" in r.stderr, (bad, r.stderr)
