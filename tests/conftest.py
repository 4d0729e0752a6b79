import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")

import pytest  # noqa: E402

import envs  # noqa: E402,F401


@pytest.fixture(scope="session")
def mdp1():
    return envs.make_mdp("SlipperyDistShift1-v0")


@pytest.fixture(scope="session")
def mdp2():
    return envs.make_mdp("SlipperyDistShift2-v0")
