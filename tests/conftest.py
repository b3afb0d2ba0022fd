import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

from fvk.numerics.fft import HAVE_FFTW  # noqa: E402

BACKENDS = ["numpy"] + (["fftw"] if HAVE_FFTW else [])


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)
