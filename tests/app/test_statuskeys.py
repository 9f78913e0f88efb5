"""The keys of ``mtusp status``: the desk's keys to commands, and the whole thing through a pty
against a real run (mock rovers, their bridge processes, the coordinator in this process), each
key's time to the rover obeying measured from the key to the first status of the rover in the mode
it was told (printed with -s)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

from fleet.childenv import child_env
from fleet.operator import OperatorAction, OperatorReply
from mtusp.app.statuskeys import KeyDesk
from tests.app.test_fleet_loop import area, fleet_run  # noqa: F401  (the fixture)
from tests.fleet.test_operator import Operator

IDS = ["ugv1", "ugv2", "ugv3"]


def _desk():
    sent = []

    def send(command):
        sent.append(command)
        return OperatorReply(True, f"did {command.action.value}")
    return KeyDesk(send), sent


def test_keys_make_the_commands_for_the_selection_and_abort_asks_first():
    desk, sent = _desk()
    assert desk.press("p", IDS).vehicles == ()                          # nothing selected: every rover
    assert desk.press("2", IDS) is None and desk.selected == "ugv2"
    cmd = desk.press("h", IDS)
    assert cmd.action is OperatorAction.HOME and cmd.vehicles == ("ugv2",)
    assert desk.press("0", IDS) is None and desk.selected is None
    desk.press("\t", IDS), desk.press("\t", IDS)
    assert desk.selected == "ugv2" and desk.press("r", IDS).vehicles == ("ugv2",)
    desk.press("9", IDS)
    assert desk.selected == "ugv2" and desk.answer == "no vehicle 9 (the table has 3)"
    assert desk.press("a", IDS) is None and "y to confirm" in desk.answer
    assert desk.press("n", IDS) is None and desk.answer == "abort cancelled"
    desk.press("a", IDS)
    assert desk.press("y", IDS).action is OperatorAction.ABORT
    assert desk.press("x", IDS) is None                                 # not a key: nothing
    for t in desk.threads:
        t.join(5)
    assert [c.action.value for c in sent] == ["pause", "home", "resume", "abort"]
    assert desk.answer == "did abort"
    line = desk.lines(IDS)[0]
    assert "1 ugv1  2 ugv2  3 ugv3  0 all" in line and "selected: ugv2" in line


def test_a_refused_command_shows_why():
    desk = KeyDesk(lambda command: OperatorReply(False, "unknown vehicle ugv9 (the run has ugv1)"))
    desk.press("p", ["ugv1"])
    desk.threads[0].join(5)
    assert desk.lines(["ugv1"])[-1] == "> pause all: unknown vehicle ugv9 (the run has ugv1)"


class Screen:
    """``mtusp status`` on a pty: what it wrote, and keys typed into it."""

    def __init__(self, endpoint: str) -> None:
        master, slave = os.openpty()
        self.master = master
        self.proc = subprocess.Popen([sys.executable, "-m", "mtusp", "status", "--interval", "0.2",
                                      "--zenoh-connect", endpoint], stdin=slave, stdout=slave, stderr=slave,
                                     env=child_env(), close_fds=True, start_new_session=True)
        os.close(slave)
        self.text = ""
        self.cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        while True:
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            if not data:
                return
            with self.cond:
                self.text += data.decode(errors="replace")
                self.cond.notify_all()

    def frame(self) -> str:
        """The last screen drawn (after the last clear)."""
        with self.cond:
            return self.text.rsplit("\x1b[2J", 1)[-1]

    def wait(self, pred, timeout_s: float = 20.0) -> str:
        with self.cond:
            assert self.cond.wait_for(lambda: pred(self.text.rsplit("\x1b[2J", 1)[-1]), timeout_s), self.frame()
        return self.frame()

    def type(self, keys: str) -> int:
        t0 = time.monotonic_ns()
        os.write(self.master, keys.encode())
        return t0

    def close(self) -> int | None:
        if self.proc.poll() is None:
            os.write(self.master, b"q")
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        os.close(self.master)
        return self.proc.returncode


def test_status_keys_pause_resume_home_and_abort_a_real_run(area, tmp_path):  # noqa: F811
    with fleet_run(area, tmp_path) as run:
        op = Operator(run)
        got: dict = {}
        ready = threading.Event()

        def act():
            screen = Screen(run.survey.zenoh.listen[0])
            try:
                screen.wait(lambda f: all(f"\n{v} " in f for v in IDS) and "keys: p pause" in f)
                t0 = screen.type("p")
                got["pause"] = {v: op.obeyed_s(v, t0, lambda st: st.mode == "HOLD" and st.held) for v in IDS}
                screen.wait(lambda f: "> paused ugv1, ugv2, ugv3 in " in f)
                t1 = screen.type("r")
                got["resume"] = {v: op.obeyed_s(v, t1, lambda st: st.mode == "AUTO" and not st.held) for v in IDS}
                screen.wait(lambda f: "> resumed ugv1, ugv2, ugv3 in " in f)
                screen.type("2")
                screen.wait(lambda f: "selected: ugv2" in f)
                t2 = screen.type("h")
                got["home"] = op.obeyed_s("ugv2", t2, lambda st: st.mode == "RTL")
                screen.wait(lambda f: "> sent home (RTL) ugv2 in " in f)
                screen.type("a")
                screen.wait(lambda f: "y to confirm" in f)
                screen.type("n")
                screen.wait(lambda f: "> abort cancelled" in f)
                screen.type("a")
                screen.wait(lambda f: "y to confirm" in f)
                t3 = screen.type("y")
                got["abort"] = {v: op.obeyed_s(v, t3, lambda st: st.mode == "HOLD") for v in ("ugv1", "ugv3")}
                screen.wait(lambda f: "> aborted the run; held ugv1, ugv3 in " in f)
            except BaseException as exc:  # noqa: BLE001  (shown by the assertion below)
                got["error"] = repr(exc)
            finally:
                got["exit"] = screen.close()
                ready.set()

        run.when_reached("ugv1", 0.1, act, version=1)
        result = run.survey.run()
        ready.wait(30)
        op.close()
    assert "error" not in got and got["exit"] == 0, got
    assert result.outcome == "aborted", result.message
    assert [(l.vehicle, l.cause) for l in result.losses] == [("ugv2", "home")]
    print(f"\nstatus keys, key to the rover's status in the mode: pause {sorted(round(s, 3) for s in got['pause'].values())} s, "
          f"resume {sorted(round(s, 3) for s in got['resume'].values())} s, home {got['home']:.3f} s, "
          f"abort {sorted(round(s, 3) for s in got['abort'].values())} s")
