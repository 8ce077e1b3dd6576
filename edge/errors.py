"""Exception tree for adhesion-edge.

Only the CLI turns these into exit codes; library code raises them. Frame-level faults (bad CRC,
counter jumps, unknown ids ...) are *not* exceptions: they are counted rejection reasons in the
decoder, so one bad frame never stops the service.
"""

from __future__ import annotations


class EdgeError(Exception):
    """Root of every error adhesion-edge raises on purpose."""


class ConfigError(EdgeError, ValueError):
    """A configuration or scenario file is invalid. The message names the file and the key path."""

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None) -> None:
        self.file = file
        self.key = key
        where = []
        if file:
            where.append(f"in {file}")
        if key:
            where.append(f"at key '{key}'")
        super().__init__(f"{message} ({', '.join(where)})" if where else message)


class SourceError(EdgeError):
    """A frame source (bus or log file) cannot be opened or read."""
