"""deploy/vcan-setup.sh on the host: argument check, no-root and no-vcan-kernel messages/exit codes.

Creating and bringing up an interface for real (exit 0, idempotent) is tested inside the QEMU
guest (test_vcan_guest.py::test_vcan_setup_creates_and_is_idempotent): CI hosts have no vcan.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "deploy" / "vcan-setup.sh"


def _run(*args: str, user: str | None = None) -> subprocess.CompletedProcess:
    cmd = ["sh", str(SCRIPT), *args]
    if user:
        cmd = ["su", user, "-s", "/bin/sh", "-c", " ".join(cmd)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=30)


def _has_iface(name: str) -> bool:
    return Path("/sys/class/net", name).exists()


def test_rejects_a_bad_interface_name():
    p = _run("eth0")
    assert p.returncode == 1
    assert "must be vcanN" in p.stderr


def test_help_exits_0_and_documents_exit_codes():
    p = _run("--help")
    assert p.returncode == 0
    assert "Exit codes" in p.stdout and "3  the kernel has no SocketCAN" in p.stdout


@pytest.mark.skipif(shutil.which("ip") is None, reason="no ip(8) on this machine")
def test_without_root_says_so_and_exits_2():
    name = "vcan97"
    if _has_iface(name):
        pytest.skip(f"{name} exists here")
    if os.geteuid() == 0:
        if shutil.which("su") is None:
            pytest.skip("root without su: cannot drop privileges for this check")
        p = _run(name, user="nobody")
    else:
        p = _run(name)
    assert p.returncode == 2, p.stderr
    assert "needs root" in p.stderr


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None, reason="needs root and ip(8)")
def test_kernel_without_vcan_exits_3_with_advice():
    modprobe = shutil.which("modprobe")
    loadable = False
    if modprobe:
        loadable = subprocess.run([modprobe, "-n", "vcan"], capture_output=True).returncode == 0
    if Path("/sys/module/vcan").exists() or loadable:
        pytest.skip("this kernel has vcan (the success path is tested in the QEMU guest)")
    p = _run("vcan98")
    assert p.returncode == 3, (p.stdout, p.stderr)
    assert "no vcan support" in p.stderr and "linux-image-amd64" in p.stderr
    assert not _has_iface("vcan98")
