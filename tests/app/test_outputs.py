"""Output files all or nothing (mtusp.app.outputs): targets checked before any work, in one line
naming the option; a group of outputs renamed into place only when every one was written; and
the log of an unfinished run set aside, never overwritten."""

from __future__ import annotations

import os
import time

import pytest

from mission_io.mcaplog import RunLog
from mtusp.app.errors import CliError
from mtusp.app.outputs import (OutputSet, check_distinct, check_out_dir, check_target, picture_format,
                               set_aside_unfinished_log)


def test_two_options_naming_one_file_are_refused_however_spelt(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    check_distinct(("a.json", "--out"), (None, "--plot"), ("b.png", "--png"))
    with pytest.raises(CliError, match=r"^--log and --out both name './a.json'; give each its own file$"):
        check_distinct(("a.json", "--out"), (None, "--plot"), ("./a.json", "--log"))


def test_a_good_target_passes_and_leaves_nothing_behind(tmp_path):
    assert check_target(tmp_path / "plan.json", "--out") == tmp_path / "plan.json"
    (tmp_path / "old.json").write_text("{}")
    assert check_target(tmp_path / "old.json", "--out") == tmp_path / "old.json"  # an existing file: replaced later
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.json"]           # the probe is gone


def test_each_bad_target_is_one_line_naming_the_option(tmp_path):
    (tmp_path / "dir").mkdir()
    (tmp_path / "file").write_text("")
    os.mkfifo(tmp_path / "fifo")
    cases = {
        tmp_path / "dir": "is a directory; give a file name",
        tmp_path / "fifo": "is not a regular file (a device or a pipe); give a file name",
        tmp_path / "nowhere" / "p.json": f"directory {str(tmp_path / 'nowhere')!r} does not exist",
        tmp_path / "file" / "p.json": f"{str(tmp_path / 'file')!r} is not a directory",
        "/proc/p.json": "cannot write in '/proc'",    # refuses new files even for root
    }
    for target, message in cases.items():
        with pytest.raises(CliError) as err:
            check_target(target, "--out")
        assert str(err.value).startswith(f"--out {str(target)!r}") and message in str(err.value), str(err.value)


def test_a_picture_takes_the_format_of_its_suffix(tmp_path):
    assert [picture_format(f"p{s}", "--plot") for s in (".png", ".PDF", ".svg")] == ["png", "pdf", "svg"]
    with pytest.raises(CliError, match=r"--plot 'p.jpg': .*\.png, \.pdf, \.svg \(not \.jpg\)"):
        picture_format("p.jpg", "--plot")
    with pytest.raises(CliError, match=r"\(not no suffix\)"):
        picture_format("p", "--plot")


def test_an_output_directory_may_be_new_but_not_a_file_and_nothing_is_created(tmp_path):
    new = tmp_path / "runs" / "today"
    assert check_out_dir(new, "--out-dir") == new and not (tmp_path / "runs").exists()
    (tmp_path / "f").write_text("")
    with pytest.raises(CliError, match="is a file, not a directory"):
        check_out_dir(tmp_path / "f", "--out-dir")
    with pytest.raises(CliError, match=f"{str(tmp_path / 'f')!r} is not a directory"):
        check_out_dir(tmp_path / "f" / "sub", "--out-dir")


def test_outputs_appear_together_when_all_were_written(tmp_path):
    (tmp_path / "b.png").write_text("old")
    with OutputSet() as out:
        a, b = out.add(tmp_path / "a.json", "--out"), out.add(tmp_path / "b.png", "--plot")
        assert a.parent == tmp_path and a.name.startswith(".a.json.") and a.suffix == ".tmp"
        a.write_text("A")
        b.write_text("B")
        assert not (tmp_path / "a.json").exists() and (tmp_path / "b.png").read_text() == "old"
        out.commit()
    assert (tmp_path / "a.json").read_text() == "A" and (tmp_path / "b.png").read_text() == "B"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.png"]     # no temporary left


def test_a_failure_part_way_leaves_the_old_files_and_no_temporary(tmp_path):
    (tmp_path / "a.json").write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with OutputSet() as out:
            out.add(tmp_path / "a.json", "--out").write_text("new")
            out.add(tmp_path / "b.png", "--plot")
            raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"] and (tmp_path / "a.json").read_text() == "old"


def test_a_write_that_fails_is_named_by_the_option_of_the_last_file_added(tmp_path):
    with pytest.raises(CliError, match=rf"^--plot {str(tmp_path / 'b.png')!r}: cannot write: No space left on device$"):
        with OutputSet() as out:
            out.add(tmp_path / "a.json", "--out").write_text("A")
            out.add(tmp_path / "b.png", "--plot")
            raise OSError(28, "No space left on device")
    assert list(tmp_path.iterdir()) == []


def test_an_output_never_written_or_named_twice_is_refused(tmp_path):
    out = OutputSet()
    out.add(tmp_path / "a.json", "--out").write_text("A")
    with pytest.raises(CliError, match="--log and --out both name"):
        out.add(tmp_path / "a.json", "--log")
    out.add(tmp_path / "b.png", "--plot")
    with pytest.raises(CliError, match="^--plot: nothing was written$"):
        out.commit()
    out.discard()
    assert list(tmp_path.iterdir()) == []


def _log(path, *, whole: bool) -> None:
    with RunLog(path) as log:
        log.event("started", t_ns=time.time_ns())
    if not whole:  # a run killed while writing: its end (summary, footer, closing magic) never reached the disk
        with open(path, "r+b") as f:
            f.truncate(path.stat().st_size - 40)


def test_the_log_of_an_unfinished_run_is_set_aside_and_a_whole_one_left(tmp_path, capsys):
    path = tmp_path / "run.mcap"
    assert set_aside_unfinished_log(path) is None                  # nothing there
    _log(path, whole=True)
    assert set_aside_unfinished_log(path) is None and path.is_file()
    kept = []
    for _ in range(2):
        _log(path, whole=False)
        kept.append(set_aside_unfinished_log(path))
        assert not path.exists() and kept[-1].is_file()
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(kept[0].stat().st_mtime))
    assert kept[0].name == f"run-unfinished-{stamp}.mcap" and kept[1].name.startswith("run-unfinished-")
    assert kept[0] != kept[1]                                       # never overwritten
    err = capsys.readouterr().err
    assert err.count("warning: ") == 2 and f"kept as {kept[0]}" in err and "mtusp log recover" in err
