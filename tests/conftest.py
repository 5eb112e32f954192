"""Tests run with x64 available; accuracy and gradient tests ask for float64 explicitly."""

import jax
import pytest

jax.config.update("jax_enable_x64", True)

import hoopjax as hj  # noqa: E402

F64 = "float64"


@pytest.fixture
def nominal():
    return hj.pendulum()
