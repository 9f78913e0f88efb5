"""Output files written all or nothing.

Each output goes first to a hidden temporary file beside its target; only when every one of
them has been written are they renamed into place. A failure (a full disk, an unwritable
directory, Ctrl-C) leaves no target half written and no temporary behind. Targets are
checked before any work starts, so a typo in a path costs nothing.
"""

from __future__ import annotations

import os
from pathlib import Path

from mtusp.app.errors import CliError


def check_distinct(*named: tuple[str | os.PathLike | None, str]) -> None:
    """Two outputs naming the same file would overwrite each other: a one-line error, before any work."""
    seen: dict[Path, str] = {}
    for path, option in named:
        if path is None:
            continue
        key = Path(path).resolve()
        if key in seen:
            raise CliError(f"{option} and {seen[key]} both name {str(path)!r}; give each its own file")
        seen[key] = option


def check_target(path: str | os.PathLike, option: str) -> Path:
    """``path`` as an output of ``option``, or a one-line error naming what is wrong with it."""
    target = Path(path)
    if target.is_dir():
        raise CliError(f"{option} {str(target)!r} is a directory; give a file name")
    if target.exists() and not target.is_file():
        raise CliError(f"{option} {str(target)!r} is not a regular file (a device or a pipe); give a file name")
    parent = target.parent
    if not parent.exists():
        raise CliError(f"{option} {str(target)!r}: directory {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise CliError(f"{option} {str(target)!r}: {str(parent)!r} is not a directory")
    if not os.access(parent, os.W_OK):
        raise CliError(f"{option} {str(target)!r}: directory {str(parent)!r} is not writable")
    return target


class OutputSet:
    """A group of output files committed together: ``with OutputSet() as out: tmp = out.add(...)``."""

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path, str]] = []

    def add(self, target: Path, option: str) -> Path:
        """The temporary path to write ``target`` to."""
        target = check_target(target, option)
        for _, other, other_option in self._pending:
            if other.resolve() == target.resolve():
                raise CliError(f"{option} and {other_option} both name {str(target)!r}; give each its own file")
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        self._pending.append((tmp, target, option))
        return tmp

    def commit(self) -> None:
        for tmp, _, option in self._pending:
            if not tmp.exists():
                raise CliError(f"{option}: nothing was written")
        for tmp, target, option in self._pending:
            try:
                tmp.replace(target)
            except OSError as exc:
                raise CliError(f"{option} {str(target)!r}: {exc.strerror}") from None
        self._pending.clear()

    def discard(self) -> None:
        for tmp, _, _ in self._pending:
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass
        self._pending.clear()

    def __enter__(self) -> "OutputSet":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            return
        last = self._pending[-1] if self._pending else None
        self.discard()
        if isinstance(exc, OSError) and last is not None:
            # files are written right after they are added: the last one added is the one that failed
            _, target, option = last
            raise CliError(f"{option} {str(target)!r}: cannot write: {exc.strerror or exc}") from None
