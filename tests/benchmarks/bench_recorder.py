"""
Bag recorder and bag analysis speed, through bench_bags.py's functions with a quick setting.

* recorder: ``bench_bags.bench_recorder``: the recorder subprocess records 10 reliable
  sensor_msgs/Imu topics at increasing per-topic rates; the result is the highest total rate
  recorded without loss (a lower bound when the highest rate tried was lossless). Target
  10 topics x 1 kHz = 10,000 messages/s. No reference: rosbag2 (``ros2 bag record``) is not
  part of the pip-installed ROS stack.
* writer: ``bench_bags.bench_writer``: BagWriter in-process (MCAP, sqlite3) and recover() of a
  killed MCAP bag (which rewrites the file), in messages/s. No target: they bound the recorder
  and the time a recovery takes.
* analysis: ``bench_bags.bench_analysis``: ``read_bag_series`` (read + decode into numpy) of an
  MCAP and an sqlite3 bag of eight topics at 1 kHz, warm, in messages/s, next to rosbags'
  AnyReader + per-message deserialize on the same bags. Target 100,000 messages/s.

DDS: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_DOMAIN_ID from the environment (run_all
sets it). Usage: python tests/benchmarks/bench_recorder.py [--quick] [--json PATH]
"""

from __future__ import annotations

import os
import sys
from typing import Any

import benchlib

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '83')
benchlib.use_source_tree()

import bench_bags  # noqa: E402, I100  (after the environment set-up)

TARGET_RECORDER = 10000.0
TARGET_ANALYSIS = 100000.0


def collect(quick: bool = False) -> dict[str, Any]:
    """Run the recorder at 500, 1000, 2000 Hz per topic (2 s each); analyse 5 s bags."""
    rates = [500, 1000, 2000]
    duration = 1.5 if quick else 2.0
    seconds = 3.0 if quick else 5.0
    details: dict[str, Any] = {'domain_id': int(os.environ['ROS_DOMAIN_ID']),
                               'rates_per_topic': rates, 'seconds_per_rate': duration,
                               'analysis_bag_seconds': seconds}
    rows = []
    print(f'  recorder: {bench_bags.N_TOPICS} topics at {rates} Hz, {duration:g} s each',
          flush=True)
    try:
        runs = bench_bags.bench_recorder(rates, duration, 10)
        details['recorder'] = runs
        # Lossless at a nominal total rate counts as that rate (the publisher's achieved rate
        # is within 0.1 % of it, see details).
        ok = [r for r in runs if r['lost'] == 0 and r['exit_code'] == 0
              and r['achieved_total_rate'] >= 0.99 * r['target_total_rate']]
        best = max(ok, key=lambda r: r['target_total_rate']) if ok else None
        top = float(best['target_total_rate']) if best else 0.0
        bound = best is not None and best['rate_per_topic'] == max(rates)
        rows.append(benchlib.row(
            'recorder.max_lossless_msg_per_s', 'recorder max zero-loss total rate', 'msg/s',
            top, None, 'rosbag2 not installed', lower_is_better=False, target='>= 10000/s',
            check=lambda ours, _r: ours >= TARGET_RECORDER,
            note=(f'{"lower bound: " if bound else ""}highest lossless of '
                  f'{", ".join(str(r * bench_bags.N_TOPICS) for r in rates)} msg/s tried '
                  f'(publisher achieved {best["achieved_total_rate"]:.0f} msg/s); recorder '
                  f'CPU {best["recorder_cpu_us_per_msg"]:.0f} us/msg there'
                  if best else 'no rate was recorded without loss')))
    except Exception as error:  # noqa: BLE001 - reported as a row
        rows.append(benchlib.error_row('recorder.max_lossless_msg_per_s',
                                       'recorder max zero-loss total rate',
                                       f'{type(error).__name__}: {error}', '>= 10000/s'))
    print('  writer: BagWriter and recover in this process', flush=True)
    try:
        writer = bench_bags.bench_writer(50_000 if quick else 200_000)
        details['writer'] = writer
        for storage in ('mcap', 'sqlite3'):
            rows.append(benchlib.row(
                f'writer.msg_per_s.{storage}', f'BagWriter, {storage}', 'msg/s',
                writer[storage]['write_msg_per_s'], lower_is_better=False,
                note=f'{writer[storage]["messages"]} sensor_msgs/Imu on 10 topics'))
        rows.append(benchlib.row(
            'writer.recover_msg_per_s.mcap', 'recover of a killed MCAP bag', 'msg/s',
            writer['mcap']['recover_msg_per_s'], lower_is_better=False,
            note='rewrites the readable prefix into a complete file (mcap library)'))
    except Exception as error:  # noqa: BLE001 - reported as a row
        rows.append(benchlib.error_row('writer.msg_per_s.mcap', 'BagWriter',
                                       f'{type(error).__name__}: {error}'))
    print(f'  analysis: 8 topics at 1 kHz, {seconds:g} s bags', flush=True)
    try:
        analysis = bench_bags.bench_analysis(seconds, 2 if quick else 3)
        details['analysis'] = analysis
        for storage in ('mcap', 'sqlite3'):
            r = analysis[storage]
            rows.append(benchlib.row(
                f'analysis.msg_per_s.{storage}', f'analysis read+decode, {storage} (warm)',
                'msg/s', r['warm_msg_per_s'], r['rosbags_deserialize_msg_per_s'], 'rosbags',
                lower_is_better=False, target='>= 100000/s',
                check=lambda ours, _r: ours >= TARGET_ANALYSIS,
                note=(f'{r["messages"]} messages; cold {r["cold_msg_per_s"]:.0f} msg/s; '
                      'reference: rosbags AnyReader + deserialize of every message')
                if storage == 'mcap' else ''))
    except Exception as error:  # noqa: BLE001 - reported as a row
        rows.append(benchlib.error_row('analysis.msg_per_s.mcap', 'analysis read+decode',
                                       f'{type(error).__name__}: {error}', '>= 100000/s'))
    return {'rows': rows, 'details': details}


if __name__ == '__main__':
    sys.exit(benchlib.standalone(collect, __doc__.strip().splitlines()[0]))
