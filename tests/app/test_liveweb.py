"""``mtusp demo --web``: the live page in a real browser (Debian's headless Chromium, driven by
Playwright with the system browser) during a demo run: rovers drawn, the table, the event log, the
replan after the dropout redrawn, the finished run kept on the page. Skipped, saying why, where
Chromium or Playwright is not installed.

With MTUSP_SCREENSHOTS=1 the screenshot goes to docs/live-view.png (the README's); otherwise to the
test's temporary folder.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = next((p for p in ("/usr/bin/chromium", shutil.which("chromium") or "", shutil.which("chromium-browser") or "")
                 if p and Path(p).exists()), None)


def _playwright():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install playwright; it drives the system Chromium)")
    if CHROMIUM is None:
        pytest.skip("no Chromium: install Debian's chromium (apt-get install chromium)")
    return sync_playwright


class Demo:
    """``mtusp demo --web 0`` (or another command) as a child process; its output lines read on a thread."""

    def __init__(self, out_dir: Path, *args: str, command: tuple[str, ...] = ()) -> None:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        argv = command or ("demo", "--web", "0", "--out-dir", str(out_dir))
        self.proc = subprocess.Popen([sys.executable, "-m", "mtusp", *argv, *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=env)
        self.lines: list[str] = []
        self.url = ""
        self.has_url = threading.Event()
        self.staying = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            m = re.search(r"web: live view on (http://\S+)", line)
            if m:
                self.url = m.group(1)
                self.has_url.set()
            if "the finished run stays on" in line:
                self.staying.set()

    def close(self) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()   # --web-stay serves until Ctrl-C (SIGTERM alike)
        return self.proc.wait(timeout=60)


@pytest.mark.timeout(600)
def test_the_page_draws_a_demo_run_in_chromium(tmp_path):
    sync_playwright = _playwright()
    shot = ROOT / "docs" / "live-view.png" if os.environ.get("MTUSP_SCREENSHOTS") == "1" else tmp_path / "live-view.png"
    demo = Demo(tmp_path / "out", "--count", "3", "--time-scale", "5", "--web-stay")
    try:
        assert demo.has_url.wait(120), "no URL printed:\n" + "\n".join(demo.lines)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1280, "height": 860})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: m.type == "error" and errors.append(m.text))
            page.goto(demo.url)
            page.wait_for_function("window.mtuspLive.drawnRovers === 3 && window.mtuspLive.seenCount > 0", timeout=120_000)
            early = page.evaluate("({seen: window.mtuspLive.seenCount, frames: window.mtuspLive.frames})")
            # the dropout (ugv2 killed at a third) is replanned: plan v2 drawn, ugv2 lost in the table
            page.wait_for_function("window.mtuspLive.planVersion >= 2 && window.mtuspLive.rovers.ugv2 &&"
                                   " window.mtuspLive.rovers.ugv2.state === 'lost'", timeout=180_000)
            page.wait_for_function("window.mtuspLive.outcome !== null || window.mtuspLive.coverage >= 0.6", timeout=240_000)
            page.screenshot(path=str(shot))
            # close an area by dragging a box over the map's upper right: the coordinator answers, replans
            box = page.locator("#map").bounding_box()
            page.click("#close-area")
            page.mouse.move(box["x"] + 0.70 * box["width"], box["y"] + 0.10 * box["height"])
            page.mouse.down()
            page.mouse.move(box["x"] + 0.85 * box["width"], box["y"] + 0.25 * box["height"], steps=5)
            page.mouse.up()
            page.wait_for_function("document.getElementById('answer').textContent.startsWith('closed area1')",
                                   timeout=30_000)
            closed = page.evaluate("window.mtuspLive.closed")
            page.wait_for_function("window.mtuspLive.outcome !== null", timeout=240_000)
            done = page.evaluate("""() => ({state: window.mtuspLive, rows: document.querySelectorAll('#rovers tbody tr').length,
                                     log: document.querySelectorAll('#log li').length,
                                     plan: document.getElementById('plan').textContent,
                                     outcome: document.getElementById('outcome').textContent})""")
            # a second viewer joining after the end gets the finished run whole
            late = browser.new_page()
            late.goto(demo.url)
            late.wait_for_function("window.mtuspLive.outcome !== null && window.mtuspLive.drawnRovers >= 2", timeout=30_000)
            late_seen = late.evaluate("window.mtuspLive.seenCount")
            browser.close()
        assert demo.staying.wait(120), "\n".join(demo.lines)
    finally:
        demo.close()
    assert not errors, errors
    s = done["state"]
    assert done["rows"] == 3 and done["log"] > 5 and done["plan"].startswith("plan v") and "run over" in done["outcome"]
    assert s["seenCount"] > early["seen"] and s["frames"] > early["frames"]
    # the survivors drove to the end, a track each; ugv2, killed early (it may not have left its start), is
    # drawn where it was last heard
    assert set(s["rovers"]) == {"ugv1", "ugv2", "ugv3"} and all(len(s["tracks"][v]) > 3 for v in ("ugv1", "ugv3"))
    assert len(s["tracks"]["ugv2"]) >= 1 and s["rovers"]["ugv2"]["state"] == "lost"
    assert late_seen == s["seenCount"]
    assert [a["id"] for a in closed] == ["area1"] and len(closed[0]["polygon"]) == 4
    assert any("closed area1" in ln["text"] or ln["kind"] == "operator" for ln in s["log"]), s["log"][-10:]
    assert shot.stat().st_size > 10_000
    _replayed_in_the_page(sync_playwright, tmp_path / "out" / "run.mcap", s["seenCount"])


def _replayed_in_the_page(sync_playwright, log: Path, seen_live: int) -> None:
    """``mtusp log play LOG --web``: the replay bar, the run to its end, the slider back to the start."""
    play = Demo(log.parent, command=("log", "play", str(log), "--web", "0", "--speed", "20"))
    try:
        assert play.has_url.wait(60), "\n".join(play.lines)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
            page = browser.new_page()
            page.goto(play.url)
            page.wait_for_function("window.mtuspLive.outcome !== null && window.mtuspLive.replay", timeout=120_000)
            end = page.evaluate("""() => ({seen: window.mtuspLive.seenCount,
                                    bar: !document.getElementById('replay').hidden,
                                    commands: document.getElementById('commands').hidden})""")
            page.evaluate("""() => { const s = document.getElementById('time'); s.value = 0.5;
                                     s.dispatchEvent(new Event('change')); }""")
            page.wait_for_function("window.mtuspLive.outcome === null", timeout=30_000)
            back = page.evaluate("window.mtuspLive.seenCount")
            browser.close()
    finally:
        play.close()
    assert end["bar"] and end["commands"], end
    assert end["seen"] >= 0.9 * seen_live and back < end["seen"], (end, back, seen_live)
