"""
Benchmark of the bag recorder and of the bag analysis reader.

Prints numbers only (no pass/fail):

* recorder: the recorder (``python -m quad_msgs_util.cli.record``, a subprocess, DDS on
  loopback) records 10 topics (sensor_msgs/Imu, published pre-serialized, reliable) at
  increasing per-topic rates; for each rate: messages published and recorded, loss, the
  recorder's CPU time per message. The result is the highest total rate recorded without loss
  (target: 10 topics x 1 kHz = 10,000 messages/s).
* writer: ``BagWriter`` in this process, 200,000 pre-serialized sensor_msgs/Imu on 10 topics,
  in messages/s per storage, and ``recover`` of the MCAP bag as a SIGKILL leaves it (no
  summary, no metadata.yaml), which rewrites the file, in messages/s.
* analysis: ``read_bag_series`` (read + decode into numpy) of an MCAP and an sqlite3 bag with
  eight topics of the architecture at 1 kHz, cold (first call in the process) and warm, in
  messages/s (target 100,000/s), next to rosbags' AnyReader + per-message deserialize.

Usage: python tests/benchmarks/bench_bags.py [--quick] [--skip-recorder] [--skip-analysis]
       [--skip-writer]
       [--rates 250,500,1000,2000] [--duration S] [--json PATH]
DDS stays on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST), on ROS_DOMAIN_ID from the
environment (else one derived from the pid).
"""

import argparse
import json
import os
from pathlib import Path
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time

REPO_ROOT = Path(__file__).resolve().parents[2]
PKG_SRC = REPO_ROOT / 'quad_msgs_util'
sys.path.insert(0, str(REPO_ROOT / 'tests'))
try:
    import quad_msgs_util.bag.bag_writer  # noqa: F401
except ImportError:  # a plain checkout without the colcon install space
    sys.path.insert(0, str(PKG_SRC))

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))

import numpy as np  # noqa: E402

N_TOPICS = 10


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(PKG_SRC), env.get('PYTHONPATH', '')])
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _imu_bytes():
    from sensor_msgs.msg import Imu
    from rclpy.serialization import serialize_message
    msg = Imu()
    msg.header.frame_id = 'base_link'
    msg.orientation.w = 1.0
    return serialize_message(msg)


def _children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def record_run(node, rate, duration, depth, workdir):
    """Record 10 topics at ``rate`` Hz each for ``duration`` s; return a result dict."""
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosbags.highlevel import AnyReader
    from sensor_msgs.msg import Imu

    import rclpy
    topics = [f'bench_{k}' for k in range(N_TOPICS)]
    qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [node.create_publisher(Imu, t, qos) for t in topics]
    bag = Path(workdir) / f'rate_{rate}'
    cpu0 = _children_cpu()
    proc = subprocess.Popen(
        [sys.executable, '-m', 'quad_msgs_util.cli.record', '-o', str(bag), *topics],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    try:
        executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        deadline = time.monotonic() + 30
        while any(p.get_subscription_count() == 0 for p in pubs):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError('the recorder never subscribed')
        executor.remove_node(node)
        time.sleep(0.5)
        data = _imu_bytes()
        n = int(rate * duration)
        t0 = time.monotonic()
        for i in range(n):
            for p in pubs:
                p.publish(data)
            delay = t0 + (i + 1) / rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        elapsed = time.monotonic() - t0
        acked = all(p.wait_for_all_acked(Duration(seconds=10)) for p in pubs)
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        for p in pubs:
            node.destroy_publisher(p)
    cpu = _children_cpu() - cpu0
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    recorded = sum(counts.values())
    published = n * N_TOPICS
    return {
        'rate_per_topic': rate, 'target_total_rate': rate * N_TOPICS,
        'achieved_total_rate': published / elapsed, 'published': published,
        'recorded': recorded, 'lost': published - recorded, 'acked': acked,
        'recorder_cpu_s': cpu, 'recorder_cpu_us_per_msg': 1e6 * cpu / max(recorded, 1),
        'exit_code': proc.returncode, 'traceback': 'Traceback' in err,
    }


def bench_recorder(rates, duration, depth):
    """Run the recorder at each rate; return the list of results."""
    import rclpy
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    node = rclpy.create_node('bench_bag_publisher', context=context)
    results = []
    try:
        with tempfile.TemporaryDirectory() as workdir:
            for rate in rates:
                res = record_run(node, rate, duration, depth, workdir)
                results.append(res)
                print(f'  {N_TOPICS} x {rate:5d} Hz: achieved {res["achieved_total_rate"]:8.0f} '
                      f'msg/s, published {res["published"]:7d}, recorded {res["recorded"]:7d}, '
                      f'lost {res["lost"]:6d}, recorder CPU '
                      f'{res["recorder_cpu_us_per_msg"]:5.1f} us/msg, exit {res["exit_code"]}',
                      flush=True)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    return results


def bench_writer(n=200_000):
    """Time BagWriter (both storages) and recover() of a killed MCAP bag; return a dict."""
    import shutil
    from quad_msgs_util.bag.bag_writer import BagWriter, offered_qos, recover

    data = _imu_bytes()
    out = {}
    with tempfile.TemporaryDirectory() as workdir:
        for storage in ('mcap', 'sqlite3'):
            bag = Path(workdir) / f'writer_{storage}'
            t0 = time.perf_counter()
            w = BagWriter(bag, storage)
            topics = [w.add_topic(f'/t{k}', 'sensor_msgs/msg/Imu', [offered_qos()])
                      for k in range(N_TOPICS)]
            for i in range(n):
                w.write(topics[i % N_TOPICS], 1_000_000_000 + i * 100_000, data)
            w.flush()
            out[storage] = {'messages': n, 'write_msg_per_s': n / (time.perf_counter() - t0)}
            if storage == 'mcap':  # the directory as a SIGKILL leaves it
                killed = Path(workdir) / 'killed'
                shutil.copytree(bag, killed)
                t0 = time.perf_counter()
                rep = recover(killed)
                out[storage]['recover_msg_per_s'] = rep.message_count / (
                    time.perf_counter() - t0)
            w.close()
            r = out[storage]
            print(f'  {storage:7s}: BagWriter {r["write_msg_per_s"]:9.0f} msg/s'
                  + (f', recover {r["recover_msg_per_s"]:9.0f} msg/s' if 'recover_msg_per_s'
                     in r else ''), flush=True)
    return out


def _write_bag(path, storage, seconds):
    """Write 8 topics of the architecture at 1 kHz for ``seconds``; return the message count."""
    from synthetic_bags import write_run
    t = np.arange(0.0, seconds, 0.001)
    att = np.column_stack([0.2 * np.sin(t), 0.1 * np.cos(t), 0.05 * t])
    write_run(path, t, att, att + 0.01, storage=storage, lyapunov=att ** 2,
              lyapunov_rate=-att ** 2, effort=(np.full(len(t), 9.8), att),
              motor_volts=np.full((len(t), 4), 6.0), rotor_speeds=np.full((len(t), 4), 400.0),
              with_imu=True)
    return len(t) * 8


def bench_analysis(seconds, repeats):
    """Time read_bag_series and the rosbags baseline; return a dict per storage."""
    from quad_msgs_util.analysis.bag_series import read_bag_series
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    out = {}
    with tempfile.TemporaryDirectory() as workdir:
        for storage in ('mcap', 'sqlite3'):
            bag = Path(workdir) / f'bench_{storage}'
            n = _write_bag(bag, storage, seconds)
            t0 = time.perf_counter()
            series = read_bag_series(bag)
            cold = time.perf_counter() - t0
            assert series.message_count == n
            warm = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                read_bag_series(bag)
                warm.append(time.perf_counter() - t0)
            store = get_typestore(Stores.ROS2_JAZZY)
            t0 = time.perf_counter()
            with AnyReader([bag], default_typestore=store) as reader:
                for conn, _, raw in reader.messages():
                    reader.deserialize(raw, conn.msgtype)
            base = time.perf_counter() - t0
            out[storage] = {'messages': n, 'cold_msg_per_s': n / cold,
                            'warm_msg_per_s': n / statistics.median(warm),
                            'rosbags_deserialize_msg_per_s': n / base}
            r = out[storage]
            print(f'  {storage:7s}: {n} messages, read_bag_series cold '
                  f'{r["cold_msg_per_s"]:9.0f} msg/s, warm {r["warm_msg_per_s"]:9.0f} msg/s; '
                  f'rosbags read+deserialize {r["rosbags_deserialize_msg_per_s"]:9.0f} msg/s',
                  flush=True)
    return out


def main():
    """Run the benchmarks and print the results."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--quick', action='store_true', help='shorter runs')
    p.add_argument('--skip-recorder', action='store_true')
    p.add_argument('--skip-analysis', action='store_true')
    p.add_argument('--skip-writer', action='store_true')
    p.add_argument('--rates', help='per-topic rates in Hz, comma-separated')
    p.add_argument('--duration', type=float, help='seconds of publishing per rate')
    p.add_argument('--depth', type=int, default=10, help='publisher history depth (plant: 10)')
    p.add_argument('--json', help='also write the results to this JSON file')
    a = p.parse_args()
    results = {'domain_id': int(os.environ['ROS_DOMAIN_ID']), 'cpus': os.cpu_count()}
    if not a.skip_recorder:
        rates = ([int(x) for x in a.rates.split(',')] if a.rates
                 else [500, 1000, 2000] if a.quick else [250, 500, 1000, 1500, 2000, 3000])
        duration = a.duration or (2.0 if a.quick else 4.0)
        print(f'recorder: {N_TOPICS} topics, sensor_msgs/Imu, reliable, publisher depth '
              f'{a.depth}, {duration:.0f} s per rate', flush=True)
        rec = bench_recorder(rates, duration, a.depth)
        ok = [r for r in rec if r['lost'] == 0 and r['exit_code'] == 0]
        best = max(ok, key=lambda r: r['achieved_total_rate']) if ok else None
        top = best['achieved_total_rate'] if best else 0.0
        results['recorder'] = {'runs': rec, 'max_lossless_total_rate': top}
        print(f'recorder: max total rate with zero loss {top:.0f} msg/s (target 10000)')
    if not a.skip_writer:
        print(f'writer: {N_TOPICS} topics, sensor_msgs/Imu, in this process', flush=True)
        results['writer'] = bench_writer(50_000 if a.quick else 200_000)
    if not a.skip_analysis:
        seconds = 5.0 if a.quick else 20.0
        print(f'analysis: 8 topics at 1 kHz for {seconds:.0f} s', flush=True)
        results['analysis'] = bench_analysis(seconds, 2 if a.quick else 3)
        print(f'analysis: read+decode {results["analysis"]["mcap"]["warm_msg_per_s"]:.0f} msg/s '
              'from MCAP (warm; target 100000)')
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
