"""Shared test set-up: floating-point errors raise (as in py-pde's own suite)."""

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _raise_on_fp_errors():
    with np.errstate(all="raise", under="ignore"):
        yield
