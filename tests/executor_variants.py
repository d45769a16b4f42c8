"""
Run a DDS test under each executor the nodes can use.

The default (the LeanExecutor) and rclpy's SingleThreadedExecutor (QUAD_EXECUTOR=single, also
the nodes' fallback on an rclpy the LeanExecutor was not tested with).

Usage in a test module::

    from executor_variants import both_executors, ros_env  # noqa: F401 (fixture override)

    @both_executors
    def test_something(launcher, ...): ...

``ros_env`` here overrides the conftest fixture for that module: every process the test
starts gets QUAD_EXECUTOR=single, or no QUAD_EXECUTOR at all (the product's default), so the
outcome does not depend on the shell the suite runs in. Tests without the mark run once,
with the default.
"""

from __future__ import annotations

import pytest

EXECUTORS = ('default', 'single')

#: Parametrize a test by executor (ids ``executor=default`` / ``executor=single``).
both_executors = pytest.mark.parametrize('ros_env', EXECUTORS, indirect=True,
                                         ids=[f'executor={e}' for e in EXECUTORS])


@pytest.fixture
def ros_env(ros_env: dict[str, str], request: pytest.FixtureRequest) -> dict[str, str]:
    """Return conftest's ros_env with QUAD_EXECUTOR set for this test's executor."""
    executor = getattr(request, 'param', 'default')
    if executor == 'default':
        ros_env.pop('QUAD_EXECUTOR', None)
    else:
        ros_env['QUAD_EXECUTOR'] = executor
    return ros_env
