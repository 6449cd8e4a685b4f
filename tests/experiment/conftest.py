import pytest

import sim_harness  # noqa: F401  (selects the CPU Vulkan driver before SAPIEN starts)


@pytest.fixture(scope="session")
def env():
    """One environment for the session: its renderer compiles shaders once (seconds)."""
    from sim_harness.env import BimanualEnv

    environment = BimanualEnv()
    yield environment
    environment.close()
