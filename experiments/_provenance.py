"""Provenance of a result: package versions, the commit, the machine."""

from __future__ import annotations

import functools
import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path

__all__ = ["provenance", "package_versions", "git_commit", "machine"]

_PACKAGES = ("polyopt", "numpy", "scipy", "sympy", "cvxpy", "clarabel", "scs", "daqp", "matplotlib")


@functools.lru_cache(maxsize=1)
def _package_versions() -> tuple:
    return tuple(_versions().items())


def package_versions() -> dict[str, str]:
    """Versions of Python and the packages a result depends on (read once per process)."""
    return dict(_package_versions())


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def git_commit() -> dict[str, str | bool]:
    """HEAD of the repository holding this package, and whether the tree is dirty.

    Read once per process (two ``git`` calls cost ~30 ms, a fifth of a short run).
    """
    return dict(_git_commit())


@functools.lru_cache(maxsize=1)
def _git_commit() -> tuple:
    return tuple(_read_git().items())


def _read_git() -> dict[str, str | bool]:
    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                              text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return {"commit": "unknown", "dirty": False}
    if head.returncode != 0:
        return {"commit": "unknown", "dirty": False}
    return {"commit": head.stdout.strip(), "dirty": bool(dirty.stdout.strip())}


def machine() -> dict[str, str | int]:
    """CPU model name (/proc/cpuinfo, else the platform's), logical cores and platform."""
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count() or 0, "platform": platform.platform()}


def provenance() -> dict:
    return {"versions": package_versions(), "git": git_commit(), "machine": machine()}
