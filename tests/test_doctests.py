"""The examples in the models' docstrings run and give what they say."""

import doctest

import numpy as np

import phongref.models


def test_models_doctests():
    # Other libraries in the same process may change numpy's print options.
    with np.printoptions(precision=8, suppress=False, floatmode="maxprec", legacy=False, linewidth=75):
        result = doctest.testmod(phongref.models, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 8 and result.failed == 0
