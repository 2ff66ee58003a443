import os
import pathlib

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
# Tests that start Ray start it on loopback only (kite_mj.grid sets this too).
os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"

CHECKOUT = pathlib.Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True, scope="session")
def _run_outside_the_checkout(tmp_path_factory):
    """MuJoCo writes MUJOCO_LOG.TXT into the working directory on a warning:
    run the tests from a scratch directory, so that nothing lands in the checkout."""
    before = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    os.chdir(before)


@pytest.fixture(scope="session")
def kite():
    from kite_mj.kite import Kite

    return Kite.build()
