import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _polyopt_tmp_cache(tmp_path_factory):
    """Point the codegen disk cache at a session temporary directory (never the user's)."""
    path = tmp_path_factory.getbasetemp() / "polyopt-cache"
    old = os.environ.get("POLYOPT_CACHE_DIR")
    os.environ["POLYOPT_CACHE_DIR"] = str(path)
    yield path
    if old is None:
        os.environ.pop("POLYOPT_CACHE_DIR", None)
    else:
        os.environ["POLYOPT_CACHE_DIR"] = old
