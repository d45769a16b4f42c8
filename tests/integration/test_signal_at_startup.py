"""
A SIGINT or SIGTERM at any moment of a node's start-up or close is a clean stop (issue 16).

launch stops a vehicle when one of its nodes exits, sometimes while another is still inside
``rclpy.init()``: the plant then printed a KeyboardInterrupt traceback from ``run_nodes``.
quad_msgs_util.ros.node_runtime now records the signal (its Python-level handler raises
nothing) and rclpy's own handlers, installed by ``rclpy.init()`` on top of it, shut the
context down as before. Each case runs a node's real ``main`` (plant_node, controller_node) in
a child process:

- hooked: the child signals itself from inside each step of start-up (before ``rclpy.init``,
  inside it between rcl's part and rclpy's handlers, after it, inside rclpy's Node
  constructor, halfway through the node's own constructor, inside the executor's
  construction, in the first spin), twice inside a constructor, and a second SIGINT inside
  ``destroy_node`` after a first one while spinning. Each hook prints that it fired, so a case
  cannot pass without its signal;
- rclpy's handler: a SIGINT or SIGTERM while spinning must still shut the context down (rclpy's
  C handler did it, not our close): checked from inside ``destroy_node``. Without rclpy's
  handler a node whose main thread waits in rcl_wait ignores the signal (the failure mode of a
  handler installed after ``rclpy.init()``);
- timed: SIGINT or SIGTERM (alternately) 0 to 0.45 s after ``run_nodes`` has installed its
  handler (the child's imports done), plant and controller;
- installed executables: an idle controller (nothing to control: its main thread waits) and a
  plant alone stop on SIGINT / SIGTERM after start-up.

Expected every time: exit code 0 (what a stop by signal always returned, as rclcpp's nodes),
no traceback, nothing but the nodes' own log lines. Not covered: the interpreter's start-up
and the imports before ``run_nodes`` (Python's default handlers; see node_runtime).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import re
import signal
import subprocess
import sys
import time
from typing import Any

import pytest
import ros_processes

pytestmark = pytest.mark.integration
launcher = ros_processes.launcher  # fixture

CHILD = r"""
import importlib, os, signal, sys, threading, time
module, HOOK, SIG = sys.argv[1], sys.argv[2], getattr(signal, sys.argv[3])
import rclpy, rclpy.node
from quad_msgs_util.ros import node_runtime
main = importlib.import_module(module).main


def fire(where):
    print('hook fired: ' + where, file=sys.stderr, flush=True)
    os.kill(os.getpid(), SIG)
    time.sleep(0.2)  # the signal is handled here, inside the hooked call


def wrap(owner, name, point, before=False, once=True):
    original = getattr(owner, name)
    done = []

    def hooked(*args, **kwargs):
        if HOOK == point and before and not (once and done):
            done.append(1)
            fire(point)
        result = original(*args, **kwargs)
        if HOOK == point and not before and not (once and done):
            done.append(1)
            fire(point)
        return result
    setattr(owner, name, hooked)


wrap(rclpy, 'init', 'before_init', before=True)
wrap(rclpy, 'install_signal_handlers', 'in_rcl_init', before=True)  # rclpy.init calls it last
wrap(rclpy, 'init', 'after_init')
wrap(rclpy.node.Node, '__init__', 'in_node')
wrap(rclpy.node.Node, 'create_subscription', 'in_entities', before=True)
wrap(node_runtime, 'make_executor', 'in_executor')
if HOOK == 'twice':
    original_init = rclpy.node.Node.__init__

    def twice(*args, **kwargs):
        original_init(*args, **kwargs)
        print('hook fired: twice', file=sys.stderr, flush=True)
        os.kill(os.getpid(), SIG)
        time.sleep(0.2)
        os.kill(os.getpid(), SIG)
        time.sleep(0.2)
        print('still here after two signals', flush=True)
    rclpy.node.Node.__init__ = twice
if HOOK in ('in_spin', 'in_close', 'rclpy_handler'):
    make_executor = node_runtime.make_executor

    def hooked_make_executor(*args, **kwargs):
        executor = make_executor(*args, **kwargs)
        original_spin_once = executor.spin_once

        def spin_once(*args, **kwargs):
            if not getattr(executor, 'spun', False):
                executor.spun = True
                if HOOK == 'in_spin':
                    fire('in_spin')
                else:
                    print('spinning', file=sys.stderr, flush=True)
                    threading.Timer(0.3, os.kill, (os.getpid(), SIG)).start()
            return original_spin_once(*args, **kwargs)
        executor.spin_once = spin_once
        return executor
    node_runtime.make_executor = hooked_make_executor
if HOOK == 'in_close':
    wrap(rclpy.node.Node, 'destroy_node', 'in_close', before=True)
if HOOK == 'rclpy_handler':
    original_destroy = rclpy.node.Node.destroy_node

    def destroy_node(self):
        deadline = time.monotonic() + 5.0
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.01)
        print('hook fired: rclpy_handler; context shut down by the signal: '
              + str(not rclpy.ok()), file=sys.stderr, flush=True)
        return original_destroy(self)
    rclpy.node.Node.destroy_node = destroy_node

class Marked(node_runtime.StopSignals):
    def __init__(self):
        super().__init__()
        print('imported', flush=True)  # and run_nodes' handler installed: the sweep starts here


node_runtime.StopSignals = Marked
code = main()
print('returned', code, flush=True)
sys.exit(code)
"""

PLANT, CONTROLLER = 'quad_plant.plant_node', 'quad_control.controller_node'
#: (node, hook, signal): every start-up step, each with both nodes or both signals somewhere.
HOOKED = [
    (PLANT, 'before_init', 'SIGINT'), (CONTROLLER, 'in_rcl_init', 'SIGTERM'),
    (PLANT, 'after_init', 'SIGTERM'), (CONTROLLER, 'in_node', 'SIGINT'),
    (PLANT, 'in_entities', 'SIGINT'), (CONTROLLER, 'in_entities', 'SIGTERM'),
    (CONTROLLER, 'in_executor', 'SIGINT'), (PLANT, 'in_spin', 'SIGTERM'),
    (CONTROLLER, 'twice', 'SIGINT'), (PLANT, 'in_close', 'SIGINT'),
    (PLANT, 'rclpy_handler', 'SIGINT'), (CONTROLLER, 'rclpy_handler', 'SIGTERM'),
]
DELAYS = (0.0, 0.01, 0.03, 0.08, 0.2, 0.45)  # s after run_nodes installed its handler
TIMEOUT = 60.0  # s for one child: its imports take 1.5 s on a loaded 2-core machine
#: What a clean stop may print: the nodes' own INFO/WARN log lines and the child's markers.
ALLOWED = re.compile(r'^(\[(INFO|WARN)\] \[[0-9.]+\] \[[\w./]+\]: |imported$|returned 0$|'
                     r'hook fired: |spinning$|still here)')


def _run(ros_env: dict, module: str, hook: str, sig: str, delay: float = -1.0) -> str:
    """Run one child; signal it ``delay`` s after its imports unless a hook does. Problems."""
    # Unbuffered: readline() takes nothing past the first line, communicate() reads the rest.
    process = subprocess.Popen([sys.executable, '-c', CHILD, module, hook, sig], env=ros_env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, bufsize=0)
    first = process.stdout.readline().decode(errors='replace')
    if delay >= 0.0:
        time.sleep(delay)
        process.send_signal(getattr(signal, sig))
    try:
        rest = process.communicate(timeout=TIMEOUT)[0].decode(errors='replace')
    except subprocess.TimeoutExpired:
        process.kill()
        rest = process.communicate()[0].decode(errors='replace')
        return f'no exit within {TIMEOUT:g} s of the signal:\n{first}{rest}'
    output = first + rest
    label = f'{module.split(".")[-1]} {hook} {sig}' + (f' at {delay:g} s' if delay >= 0 else '')
    problems = []
    if process.returncode != 0:
        problems.append(f'exit code {process.returncode}')
    if hook != 'none' and f'hook fired: {hook}' not in output:
        problems.append('the hook did not fire')
    if hook == 'rclpy_handler' and 'context shut down by the signal: True' not in output:
        problems.append("the signal did not shut the context down (rclpy's handler missing)")
    if hook == 'twice' and 'still here' in output:
        problems.append('a second signal during start-up did not exit at once')
    strays = [line for line in output.splitlines() if line.strip() and not ALLOWED.match(line)]
    if strays:
        problems.append(f'{len(strays)} unexpected lines, first: {strays[0]!r}')
    print(f'{label}: exit {process.returncode}' + (f' <- {problems}' if problems else ''))
    return f'{label}: {"; ".join(problems)}\n{output}' if problems else ''


def _all(cases: list[tuple], ros_env: dict) -> None:
    """Run the cases, three children at a time; fail with every problem found."""
    with ThreadPoolExecutor(max_workers=3) as pool:
        problems = [p for p in pool.map(lambda case: _run(ros_env, *case), cases) if p]
    assert not problems, '\n'.join(problems)


def test_a_signal_inside_each_start_up_step_is_a_clean_stop(ros_env: dict) -> None:
    _all(HOOKED, ros_env)


def test_sigint_or_sigterm_at_any_delay_after_the_imports_is_a_clean_stop(ros_env: dict) -> None:
    cases = [(module, 'none', ('SIGINT', 'SIGTERM')[(n + k) % 2], delay)
             for k, module in enumerate((PLANT, CONTROLLER)) for n, delay in enumerate(DELAYS)]
    _all(cases, ros_env)


def test_installed_nodes_stop_after_start_up(launcher: Any, install_exe: Any) -> None:
    """Idle controllers (their main thread waits in rcl_wait) and plants alone: exit 0."""
    processes = []
    for n, sig in enumerate((signal.SIGINT, signal.SIGTERM)):
        name = signal.Signals(sig).name
        processes.append((sig, launcher.start(f'controller {name}', [
            install_exe('quad_control', 'controller_node'), '--ros-args', '-r', f'__ns:=/c{n}'])))
        processes.append((sig, launcher.start(f'plant {name}', [
            install_exe('quad_plant', 'plant_node'), '--ros-args', '-r', f'__ns:=/p{n}'])))
    for _, process in processes:
        process.wait_for_line('controller lyapunov' if 'controller' in process.name
                              else 'failsafe hover', TIMEOUT)
    time.sleep(1.0)  # the controllers idle: no state has come, their timers are all they serve
    for sig, process in processes:
        process.send_signal(sig)
    for _, process in processes:
        assert process.wait(20.0) == 0, process.describe()
        assert 'Traceback' not in process.text(), process.describe()
