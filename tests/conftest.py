"""Suite-wide fixtures."""

import atexit
import os
import shutil
import tempfile

import pytest

# The codegen disk cache of every test (and of the worker processes campaigns and the
# reproduction start) goes to a temporary folder, never the user's cache.  Set at import
# so that module-level code and subprocesses see it too.
_CACHE = tempfile.mkdtemp(prefix="polyopt-test-cache-")
os.environ["POLYOPT_CACHE_DIR"] = _CACHE
atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)


@pytest.fixture(scope="session")
def polyopt_cache_dir() -> str:
    """The temporary codegen cache folder of this test session."""
    return _CACHE
