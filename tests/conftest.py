import os

import pytest

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def ti():
    """Taichi, initialised once for the whole test session (the test edge)."""
    from roadviz.runtime import ensure_taichi

    return ensure_taichi("cpu")
