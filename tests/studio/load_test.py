"""The studio under load (docs/RELIABILITY.md, "The studio under load"), against a running
`tpgmm studio` (a Release build: a sanitizer build measures the sanitizer).

Three phases, each with its own pass/fail check; numbers are printed (and, with --json, written):
  1. mixed load: N clients (default 50) for S seconds (default 60) each sending, in turn,
     reproduce, evaluate, fit and add (generative, direct, stats, model addition) requests built
     from the sweeping task's drawn demonstrations. Every answer must be 200 and equal, bit for
     bit, to the answer the same request got when sent alone before the load (the studio runs the
     same deterministic library code). Latency percentiles per route; the server's RSS before and
     after, and at the half: the second half must not grow it by more than 25 % (a leak under
     load grows with the requests served; a heap that has settled does not).
  2. slow clients: 20 connections that send their request one byte a second while one client
     keeps sending reproductions; each of those must be answered within 10 s (a studio with
     fewer workers than slow clients would hold them until the slow ones finish, 30 s here).
  3. a client that disconnects mid-addition: a minute-long Nelder-Mead addition whose client
     closes at once; the studio's CPU time must stop growing within 30 s (tests/studio also
     checks this; repeated here so that the load report is whole).

Usage: python3 tests/studio/load_test.py --tool build/tpgmm [--clients 50] [--seconds 60]
       [--json OUT.json]. Exit 0 when every check passed.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import http.client
import json
import multiprocessing
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Studio:
    def __init__(self, tool: str):
        self.proc = subprocess.Popen([tool, "studio", "--port", "0"], stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, text=True)
        line = self.proc.stdout.readline()
        if not line.startswith("tpgmm studio: http://"):
            raise RuntimeError("the studio did not start: " + line)
        hostport = line.split("//", 1)[1].split("/", 1)[0]
        self.host, port = hostport.rsplit(":", 1)
        self.port = int(port)

    def post(self, route: str, body: bytes, timeout: float = 300.0):
        conn = http.client.HTTPConnection(self.host, self.port, timeout=timeout)
        try:
            conn.request("POST", "/api/" + route, body=body,
                         headers={"Content-Type": "application/json"})
            res = conn.getresponse()
            return res.status, res.read()
        finally:
            conn.close()

    def stop(self) -> int:
        self.proc.terminate()
        return self.proc.wait(timeout=60)


def demos_file(entries) -> dict:
    return {"format": "tpgmm.demonstrations", "version": 1, "dim": 2, "frames": 3,
            "demos": entries}


def build_requests(studio: Studio, tool: str) -> list[tuple[str, bytes]]:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "sweeping.json"
        subprocess.run([tool, "generate", "sweeping", "-o", str(path)], check=True,
                       capture_output=True)
        sweeping = json.loads(path.read_text())
    drawn = []
    for demo in sweeping["demos"][:7]:
        stroke = [[10.0 * k, y[0], y[1]] for k, y in enumerate(demo["y"])]
        status, a = studio.post("demonstration", json.dumps(
            {"name": demo["name"], "stroke": stroke, "object": demo["frames"][1]["b"],
             "samples": 100}).encode())
        assert status == 200, a
        drawn.append(json.loads(a))
    demos = demos_file([a["demonstration"] for a in drawn[:5]])
    fit_body = json.dumps({"demonstrations": demos, "k": 4, "reg": 1e-4}).encode()
    status, a = studio.post("fit", fit_body)
    assert status == 200, a
    skill = json.loads(a)["skill"]
    new = demos_file([drawn[5]["demonstration"]])
    reqs = [("fit", fit_body),
            ("evaluate", json.dumps({"skill": skill, "demonstrations": demos}).encode())]
    for k in range(7):
        reqs.append(("reproduce", json.dumps({"skill": skill, "markers": drawn[k]["markers"],
                                              "samples": 100}).encode()))
    for method in ("generative", "direct", "stats", "addition"):
        reqs.append(("add", json.dumps({"skill": skill, "demonstrations": new,
                                        "method": method}).encode()))
    return reqs, skill, new


def percentile(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


# Timings: a reproduction's "ms", a report's "ms"/"seconds" and its EM's "ms"; compare everything
# else bit for bit.
def strip(answer: bytes):
    a = json.loads(answer)
    if isinstance(a, dict):
        a.pop("ms", None)
    if isinstance(a, dict) and isinstance(a.get("report"), dict):
        a["report"] = {k: v for k, v in a["report"].items() if k not in ("ms", "seconds")}
        if isinstance(a["report"].get("em"), dict):
            a["report"]["em"].pop("ms", None)
    return a


# What every client process needs, set before the processes fork (so nothing is pickled).
_load: dict = {}


def _client(c: int):
    """One client: requests in turn until the end time; (latencies per route, failures)."""
    studio, reqs, want, t_end = _load["studio"], _load["reqs"], _load["want"], _load["t_end"]
    latencies: dict[str, list[float]] = {}
    failures: list[str] = []
    n = c
    while time.time() < t_end:
        i = n % len(reqs)
        n += 1
        route, body = reqs[i]
        t0 = time.monotonic()
        try:
            status, answer = studio.post(route, body)
        except Exception as e:  # noqa: BLE001 - every failure is reported, none hidden
            failures.append(f"{route}: {type(e).__name__}: {e}")
            continue
        latencies.setdefault(route, []).append((time.monotonic() - t0) * 1000)
        if status != 200 or strip(answer) != want[i]:
            failures.append(f"{route}: status {status}: {answer[:200]!r}")
    return latencies, failures


def mixed_load(studio: Studio, reqs, clients: int, seconds: float) -> dict:
    want = {}
    for i, (route, body) in enumerate(reqs):
        status, answer = studio.post(route, body)
        assert status == 200, answer
        want[i] = strip(answer)
    rss_before = rss_mib(studio.proc.pid)
    t_start = time.monotonic()
    # Each client is a process of its own: as threads of one Python process, 50 clients shared one
    # interpreter lock and (against the server's 32 busy workers) a sliver of the CPU, and a client
    # then waited over a second between connecting and sending its request, which the server
    # rightly treats as a slow client (it closes a connection idle for its 1 s keep-alive).
    _load.update(studio=studio, reqs=reqs, want=want, t_end=time.time() + seconds)
    rss_half = []

    def sampler():
        time.sleep(seconds / 2)
        rss_half.append(rss_mib(studio.proc.pid))

    s = threading.Thread(target=sampler)
    s.start()
    latencies: dict[str, list[float]] = {}
    failures: list[str] = []
    with concurrent.futures.ProcessPoolExecutor(
            max_workers=clients, mp_context=multiprocessing.get_context("fork")) as pool:
        for lat, fail in pool.map(_client, range(clients)):
            for route, xs in lat.items():
                latencies.setdefault(route, []).extend(xs)
            failures.extend(fail)
    s.join()
    wall = time.monotonic() - t_start
    rss_after = rss_mib(studio.proc.pid)
    routes = {}
    for route, xs in sorted(latencies.items()):
        routes[route] = {"n": len(xs), "p50_ms": round(statistics.median(xs), 1),
                         "p90_ms": round(percentile(xs, 90), 1),
                         "p99_ms": round(percentile(xs, 99), 1),
                         "max_ms": round(max(xs), 1)}
    total = sum(r["n"] for r in routes.values())
    growth = (rss_after - rss_half[0]) / rss_half[0]
    return {"clients": clients, "seconds": round(wall, 1), "requests": total,
            "per_second": round(total / wall, 1), "failures": failures[:20],
            "failure_count": len(failures), "routes": routes,
            "rss_mib": {"before": round(rss_before, 1), "half": round(rss_half[0], 1),
                        "after": round(rss_after, 1)},
            "second_half_growth": round(growth, 3),
            "passed": not failures and growth <= 0.25}


def slow_clients(studio: Studio, reqs, count: int = 20, hold: float = 30.0) -> dict:
    request = (f"POST /api/reproduce HTTP/1.1\r\nHost: {studio.host}:{studio.port}\r\n"
               "Content-Type: application/json\r\n").encode()
    socks = []
    for _ in range(count):
        s = socket.create_connection((studio.host, studio.port), timeout=60)
        socks.append(s)
    stop = threading.Event()

    def trickle():
        k = 0
        while not stop.is_set() and k < len(request):
            for s in socks:
                try:
                    s.sendall(request[k:k + 1])
                except OSError:
                    pass
            k += 1
            stop.wait(1.0)

    t = threading.Thread(target=trickle)
    t.start()
    reproduce = next(body for route, body in reqs if route == "reproduce")
    times = []
    failures = []
    t_end = time.monotonic() + hold
    while time.monotonic() < t_end:
        t0 = time.monotonic()
        try:
            status, answer = studio.post("reproduce", reproduce, timeout=hold + 30)
            if status != 200:
                failures.append(f"status {status}")
        except Exception as e:  # noqa: BLE001
            failures.append(f"{type(e).__name__}: {e}")
        times.append((time.monotonic() - t0) * 1000)
    stop.set()
    t.join()
    dropped = 0
    for s in socks:
        try:
            s.settimeout(0.5)
            if s.recv(1) == b"":
                dropped += 1
        except OSError:
            pass
        s.close()
    return {"slow_clients": count, "held_seconds": hold, "answered": len(times),
            "p50_ms": round(statistics.median(times), 1), "max_ms": round(max(times), 1),
            "slow_connections_closed_by_server": dropped, "failures": failures,
            "passed": not failures and max(times) < 10000}


def disconnect_mid_addition(studio: Studio, skill, new) -> dict:
    body = json.dumps({"skill": skill, "method": "addition", "demonstrations": new,
                       "options": {"optimizer": "neldermead", "max_evaluations": 1000000,
                                   "ftol_rel": 0, "xtol_rel": 0}}).encode()
    with socket.create_connection((studio.host, studio.port), timeout=10) as s:
        s.sendall(f"POST /api/add HTTP/1.1\r\nHost: {studio.host}:{studio.port}\r\n"
                  f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
                  .encode() + body)
        c0 = cpu_seconds(studio.proc.pid)
        deadline = time.monotonic() + 30
        while cpu_seconds(studio.proc.pid) - c0 < 0.5:
            if time.monotonic() > deadline:
                return {"passed": False, "why": "the addition never started"}
            time.sleep(0.1)
    t_closed = time.monotonic()
    while True:
        c0, t0 = cpu_seconds(studio.proc.pid), time.monotonic()
        time.sleep(1.0)
        rate = (cpu_seconds(studio.proc.pid) - c0) / (time.monotonic() - t0)
        if rate < 0.25:
            return {"passed": True, "stopped_within_s": round(time.monotonic() - t_closed, 1)}
        if time.monotonic() - t_closed > 30:
            return {"passed": False, "why": f"still computing ({rate:.2f} CPU s/s) after 30 s"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tool", default=os.environ.get("TPGMM_CLI", "build/tpgmm"))
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--json", help="also write the report here")
    args = ap.parse_args()
    studio = Studio(args.tool)
    try:
        reqs, skill, new = build_requests(studio, args.tool)
        report = {"mixed": mixed_load(studio, reqs, args.clients, args.seconds)}
        print(json.dumps({"mixed": report["mixed"]}, indent=1), flush=True)
        report["slow"] = slow_clients(studio, reqs)
        print(json.dumps({"slow": report["slow"]}, indent=1), flush=True)
        report["disconnect"] = disconnect_mid_addition(studio, skill, new)
        print(json.dumps({"disconnect": report["disconnect"]}, indent=1), flush=True)
    finally:
        code = studio.stop()
    report["exit_code"] = code
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
    ok = all(report[k]["passed"] for k in ("mixed", "slow", "disconnect")) and code == 0
    print("load test:", "passed" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
