"""mtusp.app.errors.CliError: a problem with the user's input; the CLI reports it as one line
``mtusp <command>: error: ...`` and exit code 2, never a traceback."""

from __future__ import annotations

import pytest

from mtusp.app import CliError, main
from mtusp.app.errors import CliError as CliErrorItself


def test_the_cli_error_is_one_class_re_exported_by_the_app():
    assert CliError is CliErrorItself and issubclass(CliError, Exception)
    assert not issubclass(CliError, ValueError)   # the user's input, not a library's bad value


def test_a_cli_error_of_a_command_is_one_line_and_exit_2(tmp_path, capsys):
    # --plot naming a directory: mtusp.app.outputs raises CliError before any planning
    (tmp_path / "pic.png").mkdir()
    rc = main(["plan", "empty-32-32", "--start", "1,1", "--range", "5", "--seconds", "0.5",
               "--out", str(tmp_path / "plan.json"), "--plot", str(tmp_path / "pic.png")])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert err.splitlines() == [f"mtusp plan: error: --plot {str(tmp_path / 'pic.png')!r} is a directory; give a file name"], err
    assert not (tmp_path / "plan.json").exists()


def test_with_vv_the_cli_error_is_raised_for_its_traceback(tmp_path):
    (tmp_path / "pic.png").mkdir()
    with pytest.raises(CliError, match="is a directory"):
        main(["-vv", "plan", "empty-32-32", "--start", "1,1", "--range", "5", "--seconds", "0.5",
              "--out", str(tmp_path / "plan.json"), "--plot", str(tmp_path / "pic.png")])
