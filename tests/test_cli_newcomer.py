"""A newcomer's first commands (issue 13 point 6): --version, no silent listening on a virtual bus,
replay's progress bar: tests/pipeline/test_log_damage.py."""

from __future__ import annotations

import argparse
import re
from importlib.metadata import version

import pytest

from edge.cli import main
from edge.commands.run import virtual_bus_refusal


def test_version_prints_the_installed_version(capsys):
    """The version, and whether the compiled kernels run (what a fleet engineer asks first)."""
    from edge import kernels

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out == f"adhesion-edge {version('adhesion-edge')} ({kernels.status()})"
    assert re.fullmatch(r"adhesion-edge \S+ \(compiled kernels: (loaded|off \(.*\)|not used: .+)\)", out)


def test_run_refuses_the_default_virtual_bus_with_a_one_line_reason(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # what the README used to suggest: a channel but the default (in-process virtual) interface
    rc = main(["run", "--set", "can.channel=can0", "--store", str(tmp_path / "s.sqlite"), "--duration", "1"])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.startswith("error: can.interface is 'virtual'") and "'can0'" in err and err.count("\n") == 1
    assert "can.interface=socketcan" in err and "--allow-virtual" in err
    assert not (tmp_path / "s.sqlite").exists()  # refused before anything started


def _args(*sets: str, allow: bool = False) -> argparse.Namespace:
    return argparse.Namespace(set=list(sets), allow_virtual=allow)


def test_virtual_bus_is_accepted_only_when_asked_for_on_the_command_line():
    assert virtual_bus_refusal(_args(), "virtual", "can0") is not None
    assert virtual_bus_refusal(_args("can.channel=vcan0"), "virtual", "vcan0") is not None
    assert virtual_bus_refusal(_args("can.interface=virtual"), "virtual", "x") is None
    assert virtual_bus_refusal(_args(allow=True), "virtual", "x") is None
    assert virtual_bus_refusal(_args(), "socketcan", "can0") is None


def test_simulate_shows_progress_only_when_asked(tmp_path, capsys):
    from edge.paths import SCENARIO_DIR

    scenario = str(SCENARIO_DIR / "demo.yaml")
    args = ["simulate", "--scenario", scenario, "--set", "duration=2", "--out"]
    assert main([*args, str(tmp_path / "a.log"), "--progress"]) == 0
    err = capsys.readouterr().err
    assert "simulate demo (2 s)" in err and "write a.log" in err
    assert main([*args, str(tmp_path / "b.log")]) == 0  # stderr is not a terminal: quiet
    assert "write b.log" not in capsys.readouterr().err
    assert (tmp_path / "a.log").read_bytes() == (tmp_path / "b.log").read_bytes()
