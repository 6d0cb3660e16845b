import pytest

from tsm_tools.scenarios import load


@pytest.fixture
def scenario():
    return load
