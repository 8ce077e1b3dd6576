"""The replay command's allocator setting: freed memory kept for the next chunk (glibc's mallopt)."""

from __future__ import annotations

import os


def test_replay_keeps_freed_heap_unless_the_allocator_is_set(monkeypatch):
    """The replay command's allocator setting (``keep_freed_heap``): applied on glibc, left alone when
    the user's environment already sets glibc's allocator."""
    import platform

    from edge.commands.replay import keep_freed_heap

    for k in [k for k in os.environ if k.startswith("MALLOC_")]:
        monkeypatch.delenv(k)
    monkeypatch.delenv("GLIBC_TUNABLES", raising=False)
    if platform.libc_ver()[0] == "glibc":
        assert keep_freed_heap() is True
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.malloc.trim_threshold=1000000")
    assert keep_freed_heap() is False
    monkeypatch.delenv("GLIBC_TUNABLES")
    monkeypatch.setenv("MALLOC_ARENA_MAX_", "2")
    assert keep_freed_heap() is False
