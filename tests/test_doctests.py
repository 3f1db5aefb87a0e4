"""The examples in the models' docstrings run and give what they say."""

import doctest
from pathlib import Path

import numpy as np

import phongref.models


def test_models_doctests():
    # Other libraries in the same process may change numpy's print options.
    with np.printoptions(precision=8, suppress=False, floatmode="maxprec", legacy=False, linewidth=75):
        result = doctest.testmod(phongref.models, optionflags=doctest.NORMALIZE_WHITESPACE)
    # Every example in the source ran: one the parser skips would pass silently.
    examples = Path(phongref.models.__file__).read_text(encoding="utf-8").count(">>> ")
    assert examples >= 7 and result.attempted == examples and result.failed == 0
