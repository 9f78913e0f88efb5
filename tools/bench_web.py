"""What the live web page (``--web``) costs: the coordinator's CPU with and without it, and the
browser's, with 10 mock rovers reporting at 5 Hz on a 256 x 256 map.

    python tools/bench_web.py --rounds 2 --window 20

Each round runs ``mtusp demo --map Berlin_1_256 --count 10 --kill none`` twice, without and with
``--web 0`` (in turn, the order swapped every round), and measures over ``--window`` seconds once
every rover holds plan v1 (from its first progress line): the CPU of the ``mtusp demo`` process
alone (the coordinator, and with --web the live state, its Zenoh session and the page's server,
in-process; the mock rovers and bridges are children and not counted), as % of one core. With
--web, headless Chromium (Debian's, through Playwright) shows the page over the same window and
its processes' CPU (browser, renderer, GPU) is measured too, with the page's frame count. One
line per run, then the medians and the ratio with / without.
"""

from __future__ import annotations

import argparse
import os
import queue
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fleet.childenv import child_env  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")


def cpu_s(pid: int) -> float:
    """utime + stime of one process, seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def pids_with(text: str) -> list[int]:
    """The processes whose command line holds ``text``."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if text in (d / "cmdline").read_bytes().decode(errors="replace"):
                    out.append(int(d.name))
            except OSError:
                pass
    return out


def group_cpu_s(pids: list[int]) -> float:
    total = 0.0
    for p in pids:
        try:
            total += cpu_s(p)
        except OSError:
            pass
    return total


def _lines(proc) -> queue.Queue:
    q: queue.Queue = queue.Queue()

    def read() -> None:
        for line in proc.stdout:
            q.put(line)
        q.put(None)
    threading.Thread(target=read, daemon=True).start()
    return q


def _until(q: queue.Queue, pattern: str, timeout_s: float = 400.0) -> re.Match:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = q.get(timeout=max(0.1, deadline - time.monotonic()))
        if line is None:
            break
        m = re.search(pattern, line)
        if m:
            return m
    raise RuntimeError(f"the demo ended or timed out before a line matching {pattern!r}")


def one_run(web: bool, window_s: float, out: Path) -> dict:
    cmd = [sys.executable, "-m", "mtusp", "demo", "--map", "Berlin_1_256", "--count", "10", "--kill", "none",
           "--out-dir", str(out)] + (["--web", "0"] if web else [])
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=child_env(),
                            cwd=ROOT)
    q = _lines(proc)
    try:
        url = _until(q, r"web: live view on (http://\S+)").group(1) if web else None
        _until(q, r"\] seen [0-9.]+%")      # every rover holds plan v1 and drives
        if not web:
            return _measure(proc.pid, window_s)
        return _measure_with_browser(proc.pid, window_s, url)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()


def _measure(pid: int, window_s: float) -> dict:
    c0, t0 = cpu_s(pid), time.monotonic()
    time.sleep(window_s)
    return {"coordinator_pct": 100 * (cpu_s(pid) - c0) / (time.monotonic() - t0)}


def _measure_with_browser(pid: int, window_s: float, url: str) -> dict:
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="bench-web-chromium-")
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(profile, executable_path="/usr/bin/chromium", headless=True,
                                                   args=["--no-sandbox"], viewport={"width": 1280, "height": 860})
        page = ctx.new_page()
        page.goto(url)
        page.wait_for_function("window.mtuspLive.drawnRovers === 10", timeout=120_000)
        browser = pids_with(profile)
        f0 = page.evaluate("window.mtuspLive.frames")
        c0, b0, t0 = cpu_s(pid), group_cpu_s(browser), time.monotonic()
        time.sleep(window_s)
        c1, b1, t1 = cpu_s(pid), group_cpu_s(pids_with(profile)), time.monotonic()
        f1, msgs = page.evaluate("[window.mtuspLive.frames, window.mtuspLive.messages]")
        ctx.close()
    dt = t1 - t0
    return {"coordinator_pct": 100 * (c1 - c0) / dt, "browser_pct": 100 * (b1 - b0) / dt,
            "frames_per_s": (f1 - f0) / dt, "messages": msgs, "browser_processes": len(browser)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--window", type=float, default=20.0, metavar="S")
    args = ap.parse_args()
    runs: dict[bool, list[dict]] = {False: [], True: []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.rounds):
            for web in ((False, True) if k % 2 == 0 else (True, False)):
                r = one_run(web, args.window, Path(tmp) / f"r{k}-{int(web)}")
                runs[web].append(r)
                print(f"round {k + 1} {'--web' if web else 'plain'}: " + ", ".join(
                    f"{key} {v:.1f}" if isinstance(v, float) else f"{key} {v}" for key, v in r.items()), flush=True)
    plain = statistics.median(r["coordinator_pct"] for r in runs[False])
    web = statistics.median(r["coordinator_pct"] for r in runs[True])
    browser = statistics.median(r["browser_pct"] for r in runs[True])
    fps = statistics.median(r["frames_per_s"] for r in runs[True])
    print(f"median over {args.rounds} round(s) of {args.window:g} s, 10 mock rovers at 5 Hz on Berlin_1_256 (256 x 256): "
          f"coordinator {plain:.1f} % of a core without --web, {web:.1f} % with (ratio {web / plain:.2f}, "
          f"+{web - plain:.1f} points); the browser {browser:.1f} % ({fps:.1f} frames/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
