"""
``replay``: a live controller against a recorded bag, in lockstep (a regression test on data).

Replay plays the plant: it publishes the bag's recorded ``imu`` messages one at a time, as the
recorded CDR bytes (``Publisher.publish`` of serialized data), waits for the controller's
``motor_command`` answering each (same stamp), and only then publishes the next. The
setpoints and trajectories of the bag go out where the recording had them
(:mod:`quad_msgs_util.analysis.replay_stream`), each followed by a round trip to the
controller's ``get_parameters`` service before the next imu: the controller's executor runs
subscriptions before services, so when the answer comes the input has been taken (an input
published just before an imu could otherwise be read after it). The answers are then compared
with the recorded commands (:mod:`quad_msgs_util.analysis.replay_comparison`): one summary
line, ``--json`` for the whole report, ``--figure`` for |difference| per step and rotor. When
the bag holds ``attitude_reference``, the reference the controller tracked is compared with it
too: it depends on the inputs only, so a difference there means the inputs were not replayed
as recorded, whatever the law.

Exit code: 0 within ``--tolerance`` (identical for a bag our stack recorded in lockstep
against the same parameters), 1 exceeded, 2 bad input (missing, unreadable bag, a bag without
imu or motor_command, bad option), 3 no controller (none found in the namespace, or no
answer within ``--step-timeout``), 130 interrupted. Errors are one line, never a traceback.

``--compare-with OTHER_BAG`` compares the commands of two bags without ROS (e.g. a bag
recorded while ``ros2 bag play`` fed a controller, README "Replay").
"""

from __future__ import annotations

from collections import Counter
import json
import math
import sys
import time
from typing import Any, Optional, Sequence

from quad_msgs_util.cli.parser import OneLineErrorParser
from quad_msgs_util.interface import ATTITUDE_REFERENCE, IMU, MOTOR_COMMAND, ROTOR_NAMES

# The bag reader, the comparison (numpy, rosbags; matplotlib through quad_msgs_util.analysis)
# and rclpy are imported inside main(): a Ctrl-C during those seconds of imports is then a
# clean stop too.

EXIT_OK, EXIT_EXCEEDED, EXIT_INPUT, EXIT_NO_CONTROLLER, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: Message classes of the inputs a replay may publish (ReplayStream.input_types' values).
_MESSAGE_MODULES = ('geometry_msgs', 'trajectory_msgs', 'sensor_msgs')
FIGURE_TYPES = ('.png', '.pdf', '.svg')
INPUT_WAIT = 2.0  # s to wait for a subscriber of an input topic (the controller's are there)
UNANSWERED_WAIT = 0.5  # s to wait for an answer to an imu the recording has none for


class ControllerUnavailable(RuntimeError):
    """No controller answers: the one-line reason (namespace, what was waited for)."""


def parse_arguments(argv: Sequence[str]) -> Any:
    """Parse the command line (ROS arguments already removed)."""
    parser = OneLineErrorParser(
        prog='replay', description=(
            "Feed a bag's imu, setpoints and trajectories to a running controller in lockstep "
            'and compare its motor_command with the recorded one.'))
    parser.add_argument('bag', help='the recorded bag (directory, .mcap or .db3)')
    parser.add_argument('--namespace', default='',
                        help="the controller's namespace (topics imu, motor_command, ... in "
                             'it); default: the root')
    parser.add_argument('--controller-node', default='controller',
                        help="the controller's node name, relative to --namespace "
                             '(its get_parameters service is the input handshake); default '
                             '%(default)s')
    parser.add_argument('--bag-namespace', default=None,
                        help="the bag's namespace to read (default: the one holding most of "
                             'the topics)')
    parser.add_argument('--tolerance', type=float, default=0.0,
                        help='largest |difference| allowed in a velocity [rad/s] or effort [V] '
                             '(default 0: equal values)')
    parser.add_argument('--step-timeout', type=float, default=10.0,
                        help='seconds to wait for the answer to one imu (default %(default)s)')
    parser.add_argument('--wait', type=float, default=15.0,
                        help='seconds to wait for the controller to appear (default '
                             '%(default)s)')
    parser.add_argument('--max-steps', type=int, default=None,
                        help='replay only the first N imu messages')
    parser.add_argument('--json', default=None, metavar='PATH',
                        help='write the report as JSON to PATH')
    parser.add_argument('--figure', default=None, metavar='PATH',
                        help='plot |difference| per step and rotor to PATH (.png, .pdf, .svg)')
    parser.add_argument('--compare-with', default=None, metavar='BAG',
                        help="no ROS: compare the bag's motor_command with this bag's")
    args = parser.parse_args(list(argv))
    for name in ('step_timeout', 'wait'):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            parser.error(f'--{name.replace("_", "-")} {value!r}: must be a number > 0')
    if not (math.isfinite(args.tolerance) and args.tolerance >= 0):
        parser.error(f'--tolerance {args.tolerance!r}: must be a number >= 0')
    if args.max_steps is not None and args.max_steps < 1:
        parser.error(f'--max-steps {args.max_steps}: must be >= 1')
    if args.figure and not args.figure.lower().endswith(FIGURE_TYPES):
        parser.error(f'--figure {args.figure}: must end with {", ".join(FIGURE_TYPES)}')
    return args


def _message_class(msgtype: str) -> type:
    """Return the rclpy class of ``pkg/msg/Name`` (only the packages of the inputs)."""
    import importlib

    package, _, name = msgtype.split('/')
    if package not in _MESSAGE_MODULES:
        raise ValueError(f'message type {msgtype}: not one a replay publishes')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class Replayer:
    """The replay node's work: publish a step, wait for its answer; collect the answers."""

    def __init__(self, node: Any, executor: Any, stream: Any, controller: str,
                 step_timeout: float) -> None:
        from quad_msgs_util.ros.qos_profiles import command_qos, state_qos
        from rcl_interfaces.srv import GetParameters
        from geometry_msgs.msg import Vector3Stamped
        from sensor_msgs.msg import Imu, JointState

        self.node, self.executor, self.stream = node, executor, stream
        self.step_timeout = step_timeout
        self.imu_pub = node.create_publisher(Imu, IMU, state_qos())
        self.input_pubs = {key: node.create_publisher(_message_class(msgtype), key, state_qos())
                           for key, msgtype in stream.input_types.items()}
        from quad_msgs_util.analysis.replay_stream import command_from_values
        from quad_msgs_util.cdr_bytes import CdrError
        from quad_msgs_util.ros.cdr_codec import decode_joint_state

        def decode(data: bytes) -> Any:
            reading = decode_joint_state(data)  # the controller's own bytes: our CDR reader
            return command_from_values(reading.stamp_ns, reading.name, reading.velocity,
                                       reading.effort)

        self.decode, self.CdrError = decode, CdrError
        self.answer_counts: Counter[int] = Counter()  # answers received per stamp
        self.answers: list[Any] = []  # replay_comparison.Command, in arrival order
        self.malformed = 0
        node.create_subscription(JointState, MOTOR_COMMAND, self._on_command, command_qos(),
                                 raw=True)
        # The reference the controller tracks, to compare with the recorded one (only when
        # the bag has it: the controller publishes it only while someone subscribes).
        self.references: dict[int, tuple[float, float, float]] = {}
        if stream.references:
            node.create_subscription(Vector3Stamped, ATTITUDE_REFERENCE, self._on_reference,
                                     state_qos())
        self.controller = controller
        self.parameters = node.create_client(GetParameters, f'{controller}/get_parameters')
        self.GetParameters = GetParameters

    def _on_command(self, data: bytes) -> None:
        """Keep an answer (decoded: a malformed one is counted, not kept)."""
        try:
            command = self.decode(data)
        except self.CdrError:
            self.malformed += 1
            return
        self.answer_counts[command.stamp_ns] += 1
        self.answers.append(command)

    def _on_reference(self, message: Any) -> None:
        """Keep the reference of one step (the first for a stamp)."""
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        v = message.vector
        self.references.setdefault(stamp, (v.x, v.y, v.z))

    def _spin_until(self, done: Any, timeout: float) -> bool:
        """Spin until ``done()`` or ``timeout`` s; a shut-down context (SIGINT) interrupts."""
        deadline = time.monotonic() + timeout
        while not done():
            if not self.node.context.ok():
                raise KeyboardInterrupt
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))
        return True

    def connect(self, wait: float, settle: float = 0.5) -> dict[str, str]:
        """Wait for the controller (service, imu reader, command writer); return its gains."""
        service = self.parameters.srv_name
        if not self._spin_until(self.parameters.service_is_ready, wait):
            raise ControllerUnavailable(f'no controller: service {service} not found within '
                                        f'{wait:g} s (is the controller running, in this '
                                        'namespace? see --namespace, --controller-node)')
        topic = self.imu_pub.topic_name
        command = self.node.resolve_topic_name(MOTOR_COMMAND)
        if not self._spin_until(lambda: self.imu_pub.get_subscription_count() > 0
                                and self.node.count_publishers(command) > 0, wait):
            raise ControllerUnavailable(f'no controller on {topic} and {command} within '
                                        f'{wait:g} s (the controller node {self.controller} is '
                                        'there: remapped topics?)')
        for key, publisher in self.input_pubs.items():
            if not self._spin_until(lambda p=publisher: p.get_subscription_count() > 0,
                                    min(wait, INPUT_WAIT)):
                print(f'replay: warning: nothing subscribes to {publisher.topic_name}: its '
                      f'{sum(m.key == key for s in self.stream.steps for m in s.inputs)} '
                      'recorded messages will reach no one', file=sys.stderr)
        # A best-effort reader drops what arrives before it has matched the writer
        # (quad_msgs_util.cli.one_shot_publisher): let the matches settle.
        self._spin_until(lambda: False, settle)
        return self._controller_parameters()

    def _controller_parameters(self) -> dict[str, str]:
        """Ask the controller for its law and gains (the handshake; values for the report)."""
        names = ['controller', 'k1', 'k2', 'k3']
        future = self.parameters.call_async(self.GetParameters.Request(names=names))
        if not self._spin_until(future.done, self.step_timeout):
            raise ControllerUnavailable(f'no answer from {self.parameters.srv_name} within '
                                        f'{self.step_timeout:g} s')
        result = future.result()
        values = {}
        for name, value in zip(names, result.values if result else ()):
            text = {1: value.bool_value, 2: value.integer_value, 3: value.double_value,
                    4: value.string_value}.get(value.type)
            if text is not None:
                values[name] = str(text)
        return values

    def run(self) -> list[Any]:
        """Play every step; return the answers (replay_comparison.Command) as they came."""
        recorded = {command.stamp_ns for command in self.stream.recorded}
        for index, step in enumerate(self.stream.steps):
            if step.inputs:
                for message in step.inputs:
                    self.input_pubs[message.key].publish(message.data)
                self._controller_parameters()  # the inputs are taken before the next imu
            stamp = step.imu.stamp_ns
            if not self.node.context.ok():
                raise KeyboardInterrupt
            expected = self.answer_counts[stamp] + 1  # a repeated stamp: its next answer
            self.imu_pub.publish(step.imu.data)

            def answered(s: int = stamp, n: int = expected) -> bool:
                return self.answer_counts[s] >= n

            if stamp in recorded:
                if not self._spin_until(answered, self.step_timeout):
                    raise ControllerUnavailable(
                        f'no {self.node.resolve_topic_name(MOTOR_COMMAND)} answering imu '
                        f'stamped {stamp * 1e-9:.6f} s (step {index} of '
                        f'{len(self.stream.steps)}) within {self.step_timeout:g} s: the '
                        'controller stopped, or refused that imu')
            else:
                # Not answered in the recording either (refused): give it a moment.
                self._spin_until(answered, min(self.step_timeout, UNANSWERED_WAIT))
        self._spin_until(lambda: False, 0.05)  # late duplicates, counted as such
        return self.answers


def replay(args: Any, argv: Sequence[str], stream: Any) -> tuple[Any, dict]:
    """Run the replay node against the controller; return the report and run facts."""
    import rclpy
    from quad_msgs_util.analysis.replay_comparison import compare_commands, compare_references
    from quad_msgs_util.ros.node_runtime import make_executor

    rclpy.init(args=list(argv))
    try:
        node = rclpy.create_node('replay', namespace=args.namespace or None)
        executor = make_executor()
        executor.add_node(node)
        controller = args.controller_node
        if not controller.startswith('/'):
            ns = node.get_namespace().rstrip('/')
            controller = f'{ns}/{controller}'
        replayer = Replayer(node, executor, stream, controller, args.step_timeout)
        started = time.monotonic()
        parameters = replayer.connect(args.wait)
        replayed = replayer.run()
        wall = time.monotonic() - started
        facts = {'controller': controller, 'controller_parameters': parameters,
                 'imu_topic': replayer.imu_pub.topic_name, 'wall_time_s': round(wall, 3),
                 'answers': len(replayed), 'malformed_answers': replayer.malformed}
        if stream.references:
            facts['reference'] = compare_references(stream.references, replayer.references)
        executor.shutdown()
        node.destroy_node()
    except Exception:
        if rclpy.ok():
            raise
        # A Ctrl-C (or SIGTERM) shut the context down under a call in progress (rclpy's
        # handler): an interruption, not an error.
        raise KeyboardInterrupt from None
    finally:
        rclpy.try_shutdown()
    return compare_commands(stream.recorded, replayed, ROTOR_NAMES, args.tolerance), facts


def _finish(args: Any, report: Any, facts: dict) -> int:
    """Write JSON and figure, print the summary line; return the exit code."""
    from quad_msgs_util.analysis.replay_comparison import write_difference_figure

    reference = facts.pop('reference', None)
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as out:
            extra = {'reference': reference.as_dict()} if reference is not None else {}
            json.dump({**facts, **report.as_dict(), **extra}, out, indent=2)
            out.write('\n')
    if args.figure:
        write_difference_figure(report, args.figure, f'replay of {args.bag}')
    clause = reference.summary() if reference is not None else ''
    print(f'replay: {report.summary()}{"; " + clause if clause else ""}')
    return EXIT_EXCEEDED if report.exceeded else EXIT_OK


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``ros2 run quad_control replay``."""
    argv = list(sys.argv if argv is None else argv)
    step, args = 'starting', None
    try:
        from rclpy.executors import ExternalShutdownException
    except KeyboardInterrupt:
        print(f'replay: interrupted while {step}', file=sys.stderr)
        return EXIT_INTERRUPTED
    try:
        from rclpy.utilities import remove_ros_args

        args = parse_arguments(remove_ros_args(argv)[1:])
        from quad_msgs_util.analysis.bag_series import BagReadError
        from quad_msgs_util.analysis.replay_comparison import compare_commands
        from quad_msgs_util.analysis.replay_stream import (read_recorded_commands,
                                                           read_replay_stream)
        step = 'reading the bag'
        try:
            if args.compare_with:
                recorded = read_recorded_commands(args.bag, args.bag_namespace)
                replayed = read_recorded_commands(args.compare_with, None)
                report = compare_commands(recorded, replayed, ROTOR_NAMES, args.tolerance)
                return _finish(args, report, {'bag': args.bag,
                                              'compared_with': args.compare_with})
            stream = read_replay_stream(args.bag, args.bag_namespace, args.max_steps)
            for warning in stream.warnings:
                print(f'replay: warning: {warning}', file=sys.stderr)
            step = 'waiting for the controller and replaying'
            print(f'replay: {len(stream.steps)} imu steps and {stream.inputs} inputs from '
                  f'{args.bag}; waiting for the controller', file=sys.stderr, flush=True)
            report, facts = replay(args, argv, stream)
            facts = {'bag': args.bag, 'bag_namespace': stream.namespace,
                     'steps': len(stream.steps), 'inputs': stream.inputs, **facts}
            step = 'writing the report'
            return _finish(args, report, facts)
        except BagReadError as error:
            print(f'replay: error: {error}', file=sys.stderr)
            return EXIT_INPUT
    except ControllerUnavailable as error:
        print(f'replay: error: {error}', file=sys.stderr)
        return EXIT_NO_CONTROLLER
    except OSError as error:  # the JSON or figure path
        path = error.filename or (args and (args.json or args.figure))
        print(f'replay: error: cannot write {path}: {error.strerror or error}',
              file=sys.stderr)
        return EXIT_INPUT
    except (KeyboardInterrupt, ExternalShutdownException):
        print(f'replay: interrupted while {step}', file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == '__main__':
    raise SystemExit(main())
