"""A real non-virtual python-can interface through open_bus + LiveFrameSource: socketcand, against
a minimal socketcand-protocol hub on loopback (the daemon itself is not packaged for Debian).

The hub drops the first connection after a few frames. python-can's socketcand driver does not
notice (the bus just goes quiet), so ``can.idle_reopen`` makes the reader re-open the bus (a new
TCP session) after a silence, and frames keep coming.
"""

from __future__ import annotations

import socket
import threading
import time

import pytest

from edge.config import CanBusConfig
from edge.sources.bus import LiveFrameSource

PORT = 17651  # this helper's range (17600+), loopback only


class Hub(threading.Thread):
    def __init__(self, sessions):
        super().__init__(daemon=True)
        self.sessions = sessions  # list of frame lists, one per accepted connection
        self.srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.srv.bind(("127.0.0.1", PORT))
        self.srv.listen(2)
        self.srv.settimeout(60.0)
        self.accepted = 0
        self.release = threading.Event()  # set by the test once it has every frame

    def run(self):
        try:
            for frames in self.sessions:
                conn, _ = self.srv.accept()
                self.accepted += 1
                with conn:
                    conn.sendall(b"< hi >")
                    self._expect(conn, b"< open can0 >")
                    conn.sendall(b"< ok >")
                    self._expect(conn, b"< rawmode >")
                    conn.sendall(b"< ok >")
                    for can_id, ts, data in frames:
                        conn.sendall(f"< frame {can_id:X} {ts:.6f} {data.hex().upper()} >".encode())
                        time.sleep(0.002)  # frames spread out as on a bus, not a wait
                    if frames is not self.sessions[-1]:
                        continue  # closing the socket: the client sees the connection drop
                    self.release.wait(60.0)  # the last session stays open until the test is done
        except OSError:
            pass
        finally:
            self.srv.close()

    @staticmethod
    def _expect(conn, text):
        buf = b""
        while text not in buf:
            chunk = conn.recv(100)
            if not chunk:
                raise OSError("client went away")
            buf += chunk


def test_socketcand_source_reopens_after_the_connection_drops():
    first = [(0x101, 1765000000.0 + i * 0.005, bytes([i, 1, 2, 3, 4, 5, 6, 7])) for i in range(5)]
    second = [(0x102, 1765000001.0 + i * 0.005, bytes([i, 9, 9, 9, 9, 9, 9, 9])) for i in range(5)]
    try:
        hub = Hub([first, second])
    except OSError as exc:  # the port is taken by something else on this machine
        pytest.fail(f"cannot listen on 127.0.0.1:{PORT}: {exc}")
    hub.start()
    cfg = CanBusConfig(
        interface="socketcand",
        channel="can0",
        kernel_filters=False,
        idle_reopen=0.5,
        extra={"host": "127.0.0.1", "port": PORT},
    )
    src = LiveFrameSource(cfg, backoff=(0.05, 0.2), recv_timeout=0.05)
    got = []
    try:
        deadline = time.monotonic() + 60.0  # guard against a hang, not a timing assertion
        while len(got) < 10 and time.monotonic() < deadline:
            m = src.get(0.1)
            if m is not None:
                got.append(m)
        st = src.stats()
    finally:
        hub.release.set()
        src.close()
    hub.join(60.0)
    assert [m.arbitration_id for m in got] == [0x101] * 5 + [0x102] * 5
    assert [m.data[0] for m in got] == list(range(5)) * 2
    assert got[0].timestamp == pytest.approx(1765000000.0, abs=1e-6)  # the hub's timestamps
    assert st["idle_reopens"] >= 1 and st["reopens"] >= 1 and hub.accepted == 2
