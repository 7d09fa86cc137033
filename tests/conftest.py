import os

import numpy as np
import pytest
from hypothesis import settings

settings.register_profile("ci", max_examples=40, deadline=None, derandomize=True)
settings.load_profile("ci")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(autouse=True, scope="session")
def _isolated_cache(tmp_path_factory):
    """Generated scenario traces go to a temporary cache, never the user's."""
    os.environ["WASHOUT_CACHE_DIR"] = str(tmp_path_factory.mktemp("washout-cache"))
    yield
