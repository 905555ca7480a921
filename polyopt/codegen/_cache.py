"""Disk cache of generated code, keyed by a hash of (expression, options).

Entries are JSON files written atomically (temporary file in the same directory,
then ``os.replace``), so concurrent processes never read a partial entry and the
last writer wins with a complete one.  Each entry records its format, its key, the
Python it was byte-compiled for and a SHA-256 of its content; an entry that fails
any of these checks is stale or corrupt: a :class:`~polyopt.errors.CacheWarning`
says so and the caller rebuilds it (it is never used).

The directory is ``$POLYOPT_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/polyopt``,
else ``~/.cache/polyopt``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import sys
import tempfile
import warnings
from pathlib import Path

from polyopt.errors import CacheError, CacheWarning, SettingsError

__all__ = ["cache_dir", "DiskCache", "resolve_cache", "FORMAT_VERSION"]

#: Bump when the payload layout or the generated code changes meaning.
FORMAT_VERSION = 3

_log = logging.getLogger("polyopt.codegen")


def cache_dir() -> Path:
    """The cache directory (not created): ``$POLYOPT_CACHE_DIR`` or a user cache dir."""
    env = os.environ.get("POLYOPT_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "polyopt"


def _python_tag() -> str:
    import numpy
    import sympy

    return f"{sys.implementation.cache_tag}|sympy-{sympy.__version__}|numpy-{numpy.__version__}"


def _digest(entry: dict) -> str:
    body = {k: v for k, v in entry.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


class DiskCache:
    """A directory of cache entries.

    Parameters
    ----------
    root : str or Path, optional
        The directory; default :func:`cache_dir` (resolved when used, so a test may
        set ``POLYOPT_CACHE_DIR`` after import).
    """

    def __init__(self, root=None):
        self._root = None if root is None else Path(root).expanduser()

    @property
    def root(self) -> Path:
        return cache_dir() if self._root is None else self._root

    def path(self, key: str) -> Path:
        if not (isinstance(key, str) and key and all(c in "0123456789abcdef" for c in key)):
            raise SettingsError(f"`key` must be a hex digest, got {key!r}.")
        return self.root / f"{key}.json"

    def load(self, key: str) -> dict | None:
        """The payload stored under ``key``, or None (missing, stale or corrupt).

        A stale or corrupt entry emits a :class:`CacheWarning` naming the file and
        the reason; the caller then rebuilds and overwrites it.
        """
        p = self.path(key)
        try:
            text = p.read_text(encoding="utf-8")
        except (FileNotFoundError, NotADirectoryError):
            return None
        except (OSError, UnicodeDecodeError) as exc:
            self._reject(p, f"corrupt (unreadable: {exc})")
            return None
        reason = None
        try:
            entry = json.loads(text)
        except json.JSONDecodeError as exc:
            entry, reason = None, f"corrupt (not valid JSON: {exc})"
        if entry is not None:
            reason = self._check(entry, key)
        if reason:
            self._reject(p, reason)
            return None
        return entry["payload"]

    @staticmethod
    def _check(entry, key: str) -> str | None:
        if not isinstance(entry, dict) or "payload" not in entry:
            return "corrupt (no payload)"
        if entry.get("sha256") != _digest(entry):
            return "corrupt (checksum mismatch)"
        if entry.get("format") != FORMAT_VERSION:
            return f"stale (format {entry.get('format')!r}, expected {FORMAT_VERSION})"
        if entry.get("key") != key:
            return f"stale (entry is for key {str(entry.get('key'))[:12]}...)"
        if entry.get("python") != _python_tag():
            return f"stale (built for {entry.get('python')!r}, running {_python_tag()!r})"
        return None

    @staticmethod
    def _reject(path: Path, reason: str) -> None:
        msg = f"polyopt cache entry {path} is {reason}; rebuilding it."
        _log.warning(msg)
        warnings.warn(msg, CacheWarning, stacklevel=3)

    def store(self, key: str, payload: dict) -> Path:
        """Write ``payload`` under ``key`` atomically (temp file + ``os.replace``).

        Raises
        ------
        CacheError
            If the directory cannot be created or written.
        """
        p = self.path(key)
        entry = {"format": FORMAT_VERSION, "key": key, "python": _python_tag(),
                 "payload": payload}
        entry["sha256"] = _digest(entry)
        data = json.dumps(entry, sort_keys=True)
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{key[:16]}.", suffix=".tmp", dir=p.parent)
            try:
                with os.fdopen(fd, "w", encoding="utf-8") as fh:
                    fh.write(data)
                    fh.flush()
                    os.fsync(fh.fileno())
                os.replace(tmp, p)
            except BaseException:
                with _suppress():
                    os.unlink(tmp)
                raise
        except OSError as exc:
            raise CacheError(f"cannot write cache entry {p}: {exc}") from exc
        return p

    def try_store(self, key: str, payload: dict) -> Path | None:
        """:meth:`store`, but an unwritable cache only warns (the result is still used)."""
        try:
            return self.store(key, payload)
        except CacheError as exc:
            _log.warning(str(exc))
            warnings.warn(f"{exc}; continuing without caching.", CacheWarning, stacklevel=3)
            return None

    def clear(self) -> int:
        """Remove every entry; returns how many were removed."""
        n = 0
        for f in self.root.glob("*.json"):
            with _suppress():
                f.unlink()
                n += 1
        return n


class _suppress:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return exc[0] is not None and issubclass(exc[0], OSError)


def resolve_cache(cache) -> DiskCache | None:
    """``cache`` argument -> DiskCache or None (False/None: no cache; True: default dir)."""
    if cache is None or cache is False:
        return None
    if cache is True:
        return DiskCache()
    if isinstance(cache, DiskCache):
        return cache
    if isinstance(cache, (str, os.PathLike)):
        return DiskCache(cache)
    raise SettingsError(
        f"`cache` must be a bool, a directory or a DiskCache, got {type(cache).__name__}."
    )
