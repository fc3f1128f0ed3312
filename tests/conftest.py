"""Session-wide test settings: the structure cache (birod_ocp/colloc/cache.py) in a temporary
directory of the session, so the suite never writes to the user's cache directory (subprocesses
started by the tests inherit the variable)."""
import os

import pytest


@pytest.fixture(autouse=True, scope="session")
def _structure_cache_dir(tmp_path_factory):
    old = os.environ.get("BIROD_CACHE")
    os.environ["BIROD_CACHE"] = str(tmp_path_factory.mktemp("structure-cache"))
    yield
    if old is None:
        os.environ.pop("BIROD_CACHE", None)
    else:
        os.environ["BIROD_CACHE"] = old
