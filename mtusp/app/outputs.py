"""Output files written all or nothing.

Each output goes first to a hidden temporary file beside its target; only when every one of
them has been written are they renamed into place. A failure (a full disk, an unwritable
directory, Ctrl-C) leaves no target half written and no temporary behind. Targets are
checked before any work starts, so a typo in a path costs nothing.
"""

from __future__ import annotations

import os
import sys
import time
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
    _probe(parent, f"{option} {str(target)!r}")
    return target


PICTURE_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}


def picture_format(path: str | os.PathLike, option: str) -> str:
    """The picture format a file name asks for by its suffix (matplotlib writes it), or a one-line
    error naming the suffixes there are."""
    suffix = Path(path).suffix.lower()
    if suffix not in PICTURE_FORMATS:
        raise CliError(f"{option} {str(path)!r}: a picture is written in the format of its suffix: "
                       f"{', '.join(PICTURE_FORMATS)} (not {suffix or 'no suffix'!s})")
    return PICTURE_FORMATS[suffix]


def check_out_dir(path: str | os.PathLike, option: str) -> Path:
    """``path`` as an output directory of ``option`` (it may not exist yet: then the nearest
    directory above it must take new entries), or a one-line error; nothing is created."""
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise CliError(f"{option} {str(target)!r} is a file, not a directory")
    existing = target
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise CliError(f"{option} {str(target)!r}: {str(existing)!r} is not a directory")
    _probe(existing, f"{option} {str(target)!r}")
    return target


def _probe(directory: Path, what: str) -> None:
    """Create and remove a file in ``directory``: the only sure test that it takes new files (root
    passes every permission check, yet /sys, /proc and read-only mounts refuse)."""
    probe = directory / f".mtusp-probe.{os.getpid()}"
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    except OSError as exc:
        raise CliError(f"{what}: cannot write in {str(directory)!r} ({exc.strerror or exc})") from None
    try:
        os.unlink(probe)
    except OSError:
        pass


def set_aside_unfinished_log(path: Path) -> Path | None:
    """A run log at ``path`` that did not end whole (a crashed or killed run: no footer, or damaged)
    is renamed ``<name>-unfinished-<its time>.mcap`` beside it, never overwritten, with one warning
    line naming the new name; a whole one is left to be replaced. The new name, or None."""
    from mission_io.mcaplog import check_log

    if not path.is_file():
        return None
    damage = check_log(path)
    if damage is None:
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(path.stat().st_mtime))
    new = path.with_name(f"{path.stem}-unfinished-{stamp}{path.suffix}")
    k = 1
    while new.exists():
        k += 1
        new = path.with_name(f"{path.stem}-unfinished-{stamp}-{k}{path.suffix}")
    path.rename(new)
    print(f"warning: {path} is the log of a run that did not finish ({damage.what}); kept as {new} "
          f"(`mtusp log recover {new} FIXED.mcap` reads it)", file=sys.stderr, flush=True)
    return new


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
