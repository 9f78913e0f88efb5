"""The keys of ``mtusp status`` in a terminal: the operator's fleet commands without a second shell.

``p`` pause, ``r`` resume, ``h`` home, ``a`` abort (asks ``y`` to confirm; any other key cancels),
for the selected vehicle or all: the digits ``1``-``9`` select the vehicle of that row, ``0`` all,
Tab the next one (all, then each in the table's order); ``q`` quits the view. Each command goes to
the coordinator as ``mtusp fleet`` sends it (:func:`fleet.operator.send_operator_command`), from a
thread of its own so that the table keeps refreshing; its one-line answer shows under the table.

:class:`KeyDesk` is the keys' state (what is selected, an abort waiting for its ``y``, the last
answer): a key in, at most one :class:`fleet.operator.OperatorCommand` out, no terminal in it.
:func:`cbreak` puts the terminal in character mode for the view and puts it back.
"""

from __future__ import annotations

import os
import sys
import threading
from contextlib import contextmanager
from typing import Callable, Iterator

from fleet.operator import OperatorAction, OperatorCommand

__all__ = ["KeyDesk", "cbreak", "keys_usable", "read_keys"]

_ACTIONS = {"p": OperatorAction.PAUSE, "r": OperatorAction.RESUME, "h": OperatorAction.HOME}
QUIT = "q"
TAB = "\t"
CONFIRM = "y"


class KeyDesk:
    """The keys' state; ``send(command) -> OperatorReply`` (a call of
    :func:`fleet.operator.send_operator_command`), run on a thread of its own per command."""

    def __init__(self, send: Callable[[OperatorCommand], object]) -> None:
        self._send = send
        self._lock = threading.Lock()
        self.selected: str | None = None
        """The vehicle the commands are for; None: every rover."""
        self.confirming = False
        """``a`` was pressed: the next key decides (``y`` aborts)."""
        self.answer = ""
        """The last command's one-line answer (or what a key did)."""
        self.threads: list[threading.Thread] = []

    def press(self, key: str, vehicles: list[str]) -> OperatorCommand | None:
        """Act on one key, ``vehicles`` the table's rows in order; the command sent (None: none)."""
        if self.confirming:
            self.confirming = False
            if key.lower() != CONFIRM:
                self._say("abort cancelled")
                return None
            return self._dispatch(OperatorCommand(OperatorAction.ABORT))
        if key.isdigit():
            self._select(int(key), vehicles)
        elif key == TAB:
            order = [None, *vehicles]
            at = order.index(self.selected) if self.selected in order else 0
            self.selected = order[(at + 1) % len(order)]
        elif key.lower() == "a":
            self.confirming = True
            self._say("abort the run (every rover holds, the run ends)? y to confirm, any other key cancels")
        elif key.lower() in _ACTIONS:
            chosen = () if self.selected is None else (self.selected,)
            return self._dispatch(OperatorCommand(_ACTIONS[key.lower()], chosen))
        return None

    def _select(self, number: int, vehicles: list[str]) -> None:
        if number == 0:
            self.selected = None
        elif number <= len(vehicles):
            self.selected = vehicles[number - 1]
        else:
            self._say(f"no vehicle {number} (the table has {len(vehicles)})")

    def _dispatch(self, command: OperatorCommand) -> OperatorCommand:
        who = " ".join(command.vehicles) or "all"
        self._say(f"{command.action.value} {who}: sent, waiting for the coordinator")

        def ask() -> None:
            reply = self._send(command)
            self._say(reply.message if reply.ok else f"{command.action.value} {who}: {reply.message}")
        t = threading.Thread(target=ask, name=f"status-{command.action.value}", daemon=True)
        self.threads.append(t)
        t.start()
        return command

    def _say(self, text: str) -> None:
        with self._lock:
            self.answer = text

    def lines(self, vehicles: list[str]) -> list[str]:
        """The lines under the table: the keys, what is selected, the last answer."""
        rows = "  ".join(f"{k} {v}" for k, v in enumerate(vehicles[:9], start=1))
        with self._lock:
            answer = self.answer
        out = [f"keys: p pause  r resume  h home  a abort  q quit | select: {rows + '  ' if rows else ''}0 all  Tab next"
               f" | selected: {self.selected or 'all'}"]
        return out + ([f"> {answer}"] if answer else [])


@contextmanager
def cbreak(fd: int) -> Iterator[None]:
    """The terminal ``fd`` in character mode (keys come one by one, not echoed; Ctrl-C still
    interrupts) for the block, its settings put back after it."""
    import termios
    import tty

    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        yield
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def read_keys(fd: int, timeout_s: float) -> str:
    """The keys typed on ``fd`` within ``timeout_s`` ('' when none); an escape sequence (an arrow
    key) is dropped whole."""
    import select

    ready, _, _ = select.select([fd], [], [], timeout_s)
    if not ready:
        return ""
    data = os.read(fd, 64).decode(errors="replace")
    if "\x1b" in data:
        data = data.split("\x1b", 1)[0]
    return data


def keys_usable() -> bool:
    """Both ends of ``mtusp status`` are a terminal (a pipe or ``--once`` gets no keys)."""
    return sys.stdin.isatty() and sys.stdout.isatty()
