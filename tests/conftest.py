import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def kite():
    from kite_mj.kite import Kite

    return Kite.build()
