"""A damaged run log is named as such: every changed byte is found, info and export refuse it."""

from __future__ import annotations

import subprocess
import sys

import pytest

from mission_io.mcaplog import LogDamagedError, RunLog, check_log, export_topic, iter_records, log_info, recover
from fleet.childenv import child_env


def _log(path, n: int = 60):
    with RunLog(path, chunk_size=700, flush_interval_s=60.0) as log:
        for i in range(n):
            log.status("ugv1", {"i": i, "x_m": 0.5 * i}, t_ns=1_000_000_000 + i * 10_000_000)
            if i % 10 == 0:
                log.event("tick", t_ns=1_000_000_000 + i * 10_000_000 + 1, i=i)
    return path


def test_a_whole_log_checks_out_and_every_changed_byte_is_found(tmp_path):
    path = _log(tmp_path / "run.mcap")
    assert check_log(path) is None
    data = path.read_bytes()
    damaged = tmp_path / "damaged.mcap"
    missed = []
    for pos in range(8, len(data) - 8, 5):
        d = bytearray(data)
        d[pos] ^= 0x10
        damaged.write_bytes(d)
        if check_log(damaged) is None:
            missed.append(pos)
    assert not missed, f"{len(missed)} changed bytes not found, at {missed[:10]}"


def _damage_a_status_chunk(path, out):
    """Flip one byte in the middle of the file's third chunk (a status chunk)."""
    from mission_io.mcaplog import read_summary

    chunks = sorted(read_summary(path).chunk_indexes, key=lambda c: c.chunk_start_offset)
    c = chunks[2]
    d = bytearray(path.read_bytes())
    d[c.chunk_start_offset + c.chunk_length - 40] ^= 0x01
    out.write_bytes(d)
    return out


def test_info_export_and_records_refuse_a_damaged_log_naming_the_last_good_record(tmp_path):
    damaged = _damage_a_status_chunk(_log(tmp_path / "run.mcap"), tmp_path / "damaged.mcap")
    damage = check_log(damaged)
    assert damage is not None and damage.last_good is not None and 0 < damage.messages_before < 66
    text = damage.describe()
    assert "is damaged at byte" in text and f"#{damage.last_good.sequence}" in text and "mtusp log recover" in text
    with pytest.raises(LogDamagedError):
        log_info(damaged)
    import io

    out = io.StringIO()
    with pytest.raises(LogDamagedError):
        export_topic(damaged, ["/fleet/*/status"], "csv", out)
    assert out.getvalue() == ""  # nothing written before the refusal
    with pytest.raises(Exception, match="is damaged"):
        list(iter_records(damaged))
    r = recover(damaged, tmp_path / "fixed.mcap")  # recover keeps what comes before the damage
    assert r.messages == damage.messages_before and check_log(tmp_path / "fixed.mcap") is None


def test_the_cli_says_damaged_and_exits_non_zero_without_writing_rows(tmp_path):
    damaged = _damage_a_status_chunk(_log(tmp_path / "run.mcap"), tmp_path / "damaged.mcap")
    info = subprocess.run([sys.executable, "-m", "mtusp", "log", "info", str(damaged)], capture_output=True,
                          text=True, timeout=60, env=child_env())
    assert info.returncode != 0 and "is damaged" in info.stderr and "last good record" in info.stderr, info
    assert len(info.stderr.strip().splitlines()) == 1
    out = tmp_path / "rows.csv"
    export = subprocess.run([sys.executable, "-m", "mtusp", "log", "export", str(damaged), "--topic",
                             "/fleet/*/status", "--out", str(out)], capture_output=True, text=True, timeout=60,
                            env=child_env())
    assert export.returncode != 0 and "is damaged" in export.stderr and not out.exists()
    stdout = subprocess.run([sys.executable, "-m", "mtusp", "log", "export", str(damaged), "--topic",
                             "/fleet/*/status", "--format", "json"], capture_output=True, text=True, timeout=60,
                            env=child_env())
    assert stdout.returncode != 0 and stdout.stdout == ""


def test_a_killed_run_s_log_is_named_unfinished_not_damaged(tmp_path):
    path = _log(tmp_path / "run.mcap")
    data = path.read_bytes()
    cut = tmp_path / "killed.mcap"
    cut.write_bytes(data[: len(data) // 2])
    damage = check_log(cut)
    assert damage is not None and damage.unfinished and 0 < damage.messages_before < 66
    assert "without its footer: the run that wrote it was killed or crashed" in damage.describe()
