"""
Studies on Dask distributed (an optional extra): two local workers, one result.

A local cluster of two workers gives the single-process result bit for bit, and a batch
whose worker dies is rerun.

Skipped only when dask distributed is not installed (make test's venv has it:
requirements/test.txt includes requirements/dask.txt).
"""

import os

import numpy as np
import pytest

distributed = pytest.importorskip('distributed')

from quad_control.study import evaluation  # noqa: E402
from quad_control.study.dask_runner import DaskChunkRunner  # noqa: E402
from quad_control.study.study_file import load_study  # noqa: E402
from quad_control.study.tuner import tune  # noqa: E402

STEP = """name: short_step
controller: lyapunov
duration: 0.3
setpoint_deg: [20.0, 0.0, 0.0]
analysis: {kind: step}
"""
STUDY = """scenarios: [short_step.yaml]
parameters: {k1: [0.01, 0.5], k3: [0.1, 5.0]}
cost: {step.roll.overshoot_pct: 1.0, errors.roll.ise: 100.0}
robustness: {draws: 3, inertia: {range: [0.7, 1.3]}}
optimizer: {popsize: 3, maxiter: 2}
batch_size: 5
seed: 3
"""


@pytest.fixture(scope='module')
def runner():
    """Start a local cluster of two worker processes (one thread each)."""
    cluster = DaskChunkRunner(workers=2)
    yield cluster
    cluster.close()


def _study(tmp_path):
    (tmp_path / 'short_step.yaml').write_text(STEP)
    (tmp_path / 'study.yaml').write_text(STUDY)
    return load_study(str(tmp_path / 'study.yaml'))


def test_two_workers_give_the_single_process_result(tmp_path, runner):
    """Same seed, same study: the same costs, path and tuned gains, bit for bit."""
    study = _study(tmp_path)
    alone = tune(study, str(tmp_path / 'alone.jsonl'), progress=False)
    spread = tune(study, str(tmp_path / 'dask.jsonl'), chunk_runner=runner, progress=False)
    assert spread.x.tolist() == alone.x.tolist() and spread.cost == alone.cost
    assert spread.history == alone.history
    assert spread.evaluated == alone.evaluated
    assert len(runner.client.scheduler_info()['workers']) == 2


def _die_once(chunk, record, marker):
    """Kill this worker process the first time (marker file absent), then fly the chunk."""
    if not os.path.exists(marker):
        open(marker, 'w').close()
        os._exit(1)
    return evaluation.fly_chunk(chunk, record)


def test_a_dead_worker_loses_only_its_batch(tmp_path, runner):
    """The task of a worker that died is rerun on another; the numbers are unchanged."""
    study = _study(tmp_path)
    cases = evaluation.vehicle_cases(study, study.scenarios[0], np.array([[0.05, 0.5]]),
                                     evaluation.draw_set(study))
    record = evaluation.records_for(list(study.cost))
    expected = evaluation.fly_chunk(cases, record)
    marker = str(tmp_path / 'died')
    future = runner.client.submit(_die_once, cases, record, marker, pure=False, retries=3)
    assert future.result(timeout=120) == expected
    assert os.path.exists(marker)
