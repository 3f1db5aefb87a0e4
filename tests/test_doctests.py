"""The examples in the models' docstrings run and give what they say."""

import doctest

import phongref.models


def test_models_doctests():
    result = doctest.testmod(phongref.models, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 8 and result.failed == 0
