"""A real client of the Foxglove WebSocket protocol for the tests: Node with ``@foxglove/ws-protocol``
(and ``ws``) from npm, installed at test time into the session's temporary directory
(``node/foxclient.js`` subscribes to everything, decodes the JSON messages and prints a summary).
The fixture skips, naming the reason, where Node, npm or the package cannot be had."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

PACKAGES = ("@foxglove/ws-protocol@0.8.0", "ws@8")
SCRIPT = Path(__file__).parent / "node" / "foxclient.js"


class FoxClient:
    """Runs ``foxclient.js`` against a server: :meth:`watch` returns its summary (the process's JSON)."""

    def __init__(self, node: str, modules: Path) -> None:
        self.node = node
        self.env = dict(os.environ, NODE_PATH=str(modules))

    def start(self, url: str, rovers: int, timeout_s: float = 30.0) -> subprocess.Popen:
        return subprocess.Popen([self.node, str(SCRIPT), url, str(rovers), str(timeout_s)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=self.env)

    def result(self, proc: subprocess.Popen, timeout_s: float = 60.0) -> tuple[int, dict]:
        out, err = proc.communicate(timeout=timeout_s)
        try:
            return proc.returncode, json.loads(out.strip().splitlines()[-1])
        except (ValueError, IndexError):
            raise AssertionError(f"the Foxglove client printed no summary (exit {proc.returncode}): {err[-2000:]}")

    def watch(self, url: str, rovers: int, timeout_s: float = 30.0) -> tuple[int, dict]:
        return self.result(self.start(url, rovers, timeout_s), timeout_s + 30.0)


@pytest.fixture(scope="session")
def fox_client(tmp_path_factory) -> FoxClient:
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip(f"no {'node' if node is None else 'npm'} on PATH: the Foxglove client test needs Node and npm")
    prefix = tmp_path_factory.mktemp("foxglove-node")
    try:
        done = subprocess.run([npm, "install", "--prefix", str(prefix), "--no-audit", "--no-fund", "--silent",
                               *PACKAGES], capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired:
        pytest.skip("npm install of @foxglove/ws-protocol took over 240 s (no registry reachable?)")
    modules = prefix / "node_modules"
    if done.returncode != 0 or not (modules / "@foxglove" / "ws-protocol").is_dir():
        pytest.skip(f"npm could not install {' '.join(PACKAGES)}: {(done.stderr or done.stdout).strip()[-300:]}")
    return FoxClient(node, modules)
