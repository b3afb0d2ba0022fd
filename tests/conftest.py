import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

from fvk.numerics.fft import HAVE_FFTW  # noqa: E402

BACKENDS = ["numpy"] + (["fftw"] if HAVE_FFTW else [])


def pytest_collection_modifyitems(config, items):
    """The tests marked slow first, each group in its collected order: with pytest-xdist (pyproject's addopts,
    ``-n auto --dist loadgroup``) the workers take the long end-to-end tests at the start and the short ones
    fill the end, instead of one worker finishing a minute of sweeps alone."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)
