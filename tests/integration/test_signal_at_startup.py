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
- other thread: a signal while spinning that the kernel gives to a DDS thread (the main
  thread blocks it): Python then runs its handler only at the main thread's next explicit
  check, which used to be the close's first ``signal.signal()``: the old run_nodes raised
  KeyboardInterrupt there (a traceback, the nodes never destroyed; 2 runs in 20), the
  reverted f2d2c1d skipped the close silently and then ignored SIGINT and SIGTERM;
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

import json
from pathlib import Path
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

ZYGOTE = r"""
# Imports the nodes once, then forks one child per case (three at a time): each child is a
# fresh process from here on (rclpy.init, the node, spinning, the close), with its hooks and
# its output in a file of its own. It leaves with os._exit once main has returned: the C++
# libraries' static objects, inherited from this process by fork, crash in a forked child's
# exit (SIGSEGV after everything, seen here), which the installed executables below do not.
# Prints one line per case: its index and exit code.
import importlib, json, os, signal, sys, threading, time
import rclpy, rclpy.node
from quad_msgs_util.ros import node_runtime
MAINS = {m: importlib.import_module(m).main for m in sys.argv[1].split(',')}
CASES = json.loads(sys.argv[2])


def run(module, HOOK, SIG, delay):
    SIG = getattr(signal, SIG)

    def fire(where):
        print('hook fired: ' + where, file=sys.stderr, flush=True)
        os.kill(os.getpid(), SIG)
        time.sleep(0.2)  # the signal is handled here, inside the hooked call

    def wrap(owner, name, point, before=False):
        original = getattr(owner, name)
        done = []

        def hooked(*args, **kwargs):
            if HOOK == point and before and not done:
                done.append(1)
                fire(point)
            result = original(*args, **kwargs)
            if HOOK == point and not before and not done:
                done.append(1)
                fire(point)
            return result
        setattr(owner, name, hooked)

    wrap(rclpy, 'init', 'before_init', before=True)
    wrap(rclpy, 'install_signal_handlers', 'in_rcl_init', before=True)  # rclpy.init's last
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
    if HOOK in ('in_spin', 'in_close', 'rclpy_handler', 'other_thread'):
        make_executor = node_runtime.make_executor

        def hooked_make_executor(*args, **kwargs):
            executor = make_executor(*args, **kwargs)
            original_spin_once = executor.spin_once

            def spin_once(*args, **kwargs):
                if not getattr(executor, 'spun', False):
                    executor.spun = True
                    if HOOK == 'in_spin':
                        fire('in_spin')
                    elif HOOK == 'other_thread':  # the kernel must give it to a DDS thread
                        signal.pthread_sigmask(signal.SIG_BLOCK, {SIG})
                        fire('other_thread')
                    else:
                        print('spinning', file=sys.stderr, flush=True)
                        threading.Timer(0.3, os.kill, (os.getpid(), SIG)).start()
                return original_spin_once(*args, **kwargs)
            executor.spin_once = spin_once
            return executor
        node_runtime.make_executor = hooked_make_executor
    if HOOK == 'in_close':
        wrap(rclpy.node.Node, 'destroy_node', 'in_close', before=True)
    if HOOK == 'other_thread':
        original_destroy_node = rclpy.node.Node.destroy_node

        def destroyed(self):
            print('node destroyed', flush=True)
            return original_destroy_node(self)
        rclpy.node.Node.destroy_node = destroyed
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

    def begin():
        print('handler installed', flush=True)
        if delay >= 0:  # the timed sweep: a signal this long after run_nodes began
            threading.Timer(delay, os.kill, (os.getpid(), SIG)).start()

    if hasattr(node_runtime, 'StopSignals'):  # from the moment run_nodes' handler is in

        class Marked(node_runtime.StopSignals):
            def __init__(self):
                super().__init__()
                begin()
        node_runtime.StopSignals = Marked
    else:  # a run_nodes without it (before issue 16): from its start
        run_nodes = node_runtime.run_nodes

        def marked_run_nodes(*args, **kwargs):
            begin()
            return run_nodes(*args, **kwargs)
        node_runtime.run_nodes = marked_run_nodes
    code = MAINS[module]()
    print('returned', code, flush=True)
    return code


running = {}
for index, (module, hook, sig, delay, path) in enumerate(CASES):
    while len(running) >= 3:
        pid, status = os.wait()
        print(running.pop(pid), os.waitstatus_to_exitcode(status), flush=True)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        out = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(out, 1)
        os.dup2(out, 2)
        code = run(module, hook, sig, delay)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    running[pid] = index
while running:
    pid, status = os.wait()
    print(running.pop(pid), os.waitstatus_to_exitcode(status), flush=True)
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
    (CONTROLLER, 'other_thread', 'SIGINT'), (PLANT, 'other_thread', 'SIGINT'),
    (CONTROLLER, 'other_thread', 'SIGTERM'),
]
#: Seconds after run_nodes began (its handler installed) for the timed sweep.
DELAYS = (0.0, 0.002, 0.005, 0.01, 0.02, 0.03, 0.05, 0.08, 0.12, 0.2, 0.3, 0.45)
TIMEOUT = 120.0  # s for all the cases of one test on a loaded 2-core machine
#: What a clean stop may print: the nodes' own INFO/WARN log lines and the case's markers.
ALLOWED = re.compile(r'^(\[(INFO|WARN)\] \[[0-9.]+\] \[[\w./]+\]: |handler installed$|'
                     r'returned 0$|hook fired: |spinning$|still here|node destroyed$)')


def _run_all(ros_env: dict, tmp_path: Path, cases: list[tuple]) -> None:
    """Run the cases (module, hook, signal, delay) in forks of one process; fail on problems."""
    files = [str(tmp_path / f'case{n}.txt') for n in range(len(cases))]
    zygote = subprocess.run(
        [sys.executable, '-c', ZYGOTE, f'{PLANT},{CONTROLLER}',
         json.dumps([[*case, path] for case, path in zip(cases, files)])],
        env=ros_env, capture_output=True, text=True, timeout=TIMEOUT)
    assert zygote.returncode == 0, zygote.stdout + zygote.stderr
    codes = dict(tuple(map(int, line.split())) for line in zygote.stdout.splitlines())
    problems = []
    for n, (module, hook, sig, delay) in enumerate(cases):
        output = Path(files[n]).read_text(errors='replace')
        label = f'{module.split(".")[-1]} {hook} {sig}' + (f' at {delay:g} s' if delay >= 0
                                                           else '')
        found = []
        if codes.get(n) != 0:
            found.append(f'exit code {codes.get(n)}')
        if hook != 'none' and f'hook fired: {hook}' not in output:
            found.append('the hook did not fire')
        if hook == 'rclpy_handler' and 'context shut down by the signal: True' not in output:
            found.append("the signal did not shut the context down (rclpy's handler missing)")
        if hook == 'other_thread' and 'node destroyed' not in output:
            found.append('the close was skipped: the node was never destroyed')
        if hook == 'twice' and 'still here' in output:
            found.append('a second signal during start-up did not exit at once')
        strays = [line for line in output.splitlines()
                  if line.strip() and not ALLOWED.match(line)]
        if strays:
            found.append(f'{len(strays)} unexpected lines, first: {strays[0]!r}')
        print(f'{label}: exit {codes.get(n)}' + (f' <- {found}' if found else ''))
        if found:
            problems.append(f'{label}: {"; ".join(found)}\n{output}')
    assert not problems, '\n'.join(problems)


def test_a_signal_inside_each_start_up_step_is_a_clean_stop(
        ros_env: dict, tmp_path: Path) -> None:
    _run_all(ros_env, tmp_path, [(*case, -1.0) for case in HOOKED])


def test_sigint_or_sigterm_at_any_delay_after_run_nodes_began_is_a_clean_stop(
        ros_env: dict, tmp_path: Path) -> None:
    _run_all(ros_env, tmp_path, [(module, 'none', ('SIGINT', 'SIGTERM')[(n + k) % 2], delay)
                                 for k, module in enumerate((PLANT, CONTROLLER))
                                 for n, delay in enumerate(DELAYS)])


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
