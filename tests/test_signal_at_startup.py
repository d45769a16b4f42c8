"""
A SIGINT at any moment of a node's start-up or close: exit 0, no traceback (issue 16).

launch shuts a vehicle down when one of its nodes exits, sometimes while another is still
inside ``rclpy.init()``: the plant then printed a KeyboardInterrupt traceback from
``run_nodes``. Each case starts ``plant_node``'s ``main`` in a child process:

- hooked: the child sends itself SIGINT from inside ``rclpy.init`` (before and after rcl's
  part), inside the node's constructor, inside the executor's construction, and a second one
  inside ``destroy_node`` after a first one while spinning; each hook says it fired, so a case
  cannot pass without its signal;
- timed: SIGINT or SIGTERM (alternately) from the parent 0 to 0.5 s after the child's
  imports are done.

Exit code 0 for every stop by signal: what run_nodes returned for a signal while spinning
and what rclcpp nodes return (launch reports it as "finished cleanly"). The window before
``run_nodes`` (Python importing the node's modules) is not covered: a signal there is
Python's own KeyboardInterrupt, before any of our code runs.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

CHILD = """
import os, signal, sys, time
import rclpy, rclpy.node
from quad_msgs_util import node_runtime
from quad_plant.plant_node import main

HOOK = sys.argv[1]


def fire(where):
    print('hook fired: ' + where, file=sys.stderr, flush=True)
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.2)  # the signal is handled here, inside the hooked call


def wrap(owner, name, point, before=False):
    original = getattr(owner, name)

    def hooked(*args, **kwargs):
        if HOOK == point and before:
            fire(point)
        result = original(*args, **kwargs)
        if HOOK == point and not before:
            fire(point)
        return result
    setattr(owner, name, hooked)


wrap(rclpy, 'init', 'before_init', before=True)
wrap(rclpy, 'init', 'after_init')
wrap(rclpy.node.Node, '__init__', 'in_node')
wrap(node_runtime, 'make_executor', 'in_executor')
if HOOK == 'in_close':
    wrap(rclpy.node.Node, 'destroy_node', 'in_close', before=True)
    import threading
    threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
print('imported', flush=True)
code = main()
print('returned', code, flush=True)
sys.exit(code)
"""

HOOKS = ('before_init', 'after_init', 'in_node', 'in_executor', 'in_close')


def _start(ros_env: dict, hook: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-c', CHILD, hook], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(process: subprocess.Popen) -> tuple[int, str]:
    try:
        out, err = process.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
        pytest.fail(f'no exit after the signal: {out}{err}')
    return process.returncode, out + err


@pytest.mark.parametrize('hook', HOOKS)
def test_a_signal_inside_each_start_up_step_is_a_clean_stop(ros_env, hook):
    code, output = _finish(_start(ros_env, hook))
    assert f'hook fired: {hook}' in output
    assert 'Traceback' not in output, output
    assert code == 0, output


def test_sigint_or_sigterm_at_any_delay_after_the_imports_is_a_clean_stop(ros_env):
    delays = (0.0, 0.005, 0.01, 0.02, 0.03, 0.06, 0.1, 0.2, 0.35, 0.5)
    for number, delay in enumerate(delays):
        stop = (signal.SIGINT, signal.SIGTERM)[number % 2]
        process = _start(ros_env, 'none')
        assert process.stdout.readline().strip() == 'imported'
        time.sleep(delay)
        process.send_signal(stop)
        code, output = _finish(process)
        assert 'Traceback' not in output, (stop, delay, output)
        assert code == 0, (stop, delay, output)
