"""The command line: every subcommand's --help lists its own options; errors become exit codes."""

from __future__ import annotations

import pytest

from edge.cli import COMMANDS, main


@pytest.mark.parametrize(
    ("command", "option"),
    [("simulate", "--scenario"), ("replay", "LOG"), ("run", "--estimates-out"), ("watch", "--connect"),
     ("demo", "--speedup"), ("calibrate", "--runs"), ("verify", "--suite")],
)
def test_subcommand_help_lists_its_own_options(command, option, capsys):
    assert command in COMMANDS
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    assert option in capsys.readouterr().out


def test_no_command_prints_usage_and_fails(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_edge_error_is_a_one_line_message_and_exit_1(tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    assert main(["replay", str(tmp_path / "x.log"), "--config", str(missing)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "nope.yaml" in err
