"""The folder of a start-up file cache (the estimator design's, the DBC layout's): where it is, made
on demand, written atomically, kept to a number of files; every problem logged once and never an
error (a cache that cannot be used means "compute as without it").

Default place: ``$CACHE_DIRECTORY`` (systemd's ``CacheDirectory=``), else
``$XDG_CACHE_HOME/adhesion-edge``, else ``~/.cache/adhesion-edge``; with the cache's own subfolder
under it. The cache is off until :meth:`CacheFolder.configure` names a folder.
"""

from __future__ import annotations

import logging
import os
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


class CacheFolder:
    """One cache's folder. ``label`` names the cache in log lines ("estimator design cache")."""

    def __init__(self, label: str, subdir: str, log: logging.Logger) -> None:
        self.label, self.subdir, self.log = label, subdir, log
        self.path: Path | None = None  # the folder in use; None: no cache
        self.warned: set[str] = set()
        self._lock = threading.Lock()

    def default_dir(self) -> Path | None:
        """The default folder (see the module), or None when there is no home to put it in."""
        systemd = os.environ.get("CACHE_DIRECTORY", "").split(":")[0]
        if systemd:
            return Path(systemd) / self.subdir
        xdg = os.environ.get("XDG_CACHE_HOME")
        if xdg and Path(xdg).is_absolute():
            return Path(xdg) / "adhesion-edge" / self.subdir
        try:
            return Path.home() / ".cache" / "adhesion-edge" / self.subdir
        except (RuntimeError, KeyError, OSError):  # no $HOME and no passwd entry
            return None

    def configure(self, directory: str | Path | None) -> Path | None:
        """Use ``directory`` (created if missing), or no cache when it is None or cannot be made.
        Returns the folder in use."""
        with self._lock:
            self.path = None
            if directory is None:
                return None
            try:
                path = Path(directory).expanduser()
                path.mkdir(parents=True, exist_ok=True)
            except (OSError, RuntimeError) as exc:  # RuntimeError: a '~' with no home
                path = Path(directory)
                self.note(f"mkdir:{path}", "%s off: cannot create %s (%s)", self.label, path,
                          getattr(exc, "strerror", None) or exc)  # fmt: skip
                return None
            self.path = path
            return path

    def configure_from(self, cfg: Any, enabled: bool, folder: str | None) -> Path | None:
        """:meth:`configure` from a config's on/off key and folder key (null: :meth:`default_dir`;
        a relative folder is taken from the config file's folder)."""
        if not enabled:
            return self.configure(None)
        if folder:
            try:
                return self.configure(cfg.resolve(str(Path(folder).expanduser())))
            except RuntimeError:  # a '~' with no home
                return self.configure(cfg.resolve(folder))
        default = self.default_dir()
        if default is None:
            self.note("nohome", "%s off: no $CACHE_DIRECTORY, $XDG_CACHE_HOME or home folder", self.label)
        return self.configure(default)

    def note(self, tag: str, msg: str, *args: Any) -> None:
        """Log a cache problem once per kind and place (a read-only cache must not flood the log)."""
        if tag not in self.warned:
            self.warned.add(tag)
            self.log.warning(msg, *args)

    def store(self, path: Path, write: Callable[[IO[bytes]], None], keep: int, failed: str) -> bool:
        """Write the file ``path`` (in the folder) atomically: ``write`` fills a temporary file, which
        then replaces ``path``; then keep at most ``keep`` files of its suffix (the newest). False,
        logged once with ``failed`` (e.g. "computing at each start"), when it cannot be written."""
        directory = path.parent
        try:
            fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=path.suffix)
            try:
                with os.fdopen(fd, "wb") as fh:
                    write(fh)
                os.replace(tmp, path)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        except OSError as exc:
            self.note(f"write:{directory}", "%s not written in %s (%s): %s", self.label, directory,
                      exc.strerror or exc, failed)  # fmt: skip
            return False
        self.prune(directory, f"*{path.suffix}", keep)
        return True

    def prune(self, directory: Path, pattern: str, keep: int) -> None:
        """Keep at most ``keep`` files matching ``pattern`` (the most recently written); a race with
        another process pruning the same folder is harmless."""
        try:
            files = [(f.stat().st_mtime, f) for f in directory.glob(pattern)]
            if len(files) <= keep:
                return
            files.sort()
            for _, f in files[: len(files) - keep]:
                f.unlink(missing_ok=True)
        except OSError as exc:
            self.note(f"prune:{directory}", "%s: cannot prune %s (%s)", self.label, directory, exc)
