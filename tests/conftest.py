import os

import pytest

os.environ.setdefault("NUMBA_NUM_THREADS", "2")


@pytest.fixture(scope="session")
def registry():
    from sphkit.plugins import get_registry

    return get_registry()
