"""The plant's latency percentiles: within one bin of the exact nearest-rank values."""

import math
import random

import pytest
from quad_msgs_util.ros.latency_histogram import LatencyHistogram


def nearest_rank(values, fraction):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(fraction * len(ordered)))]


@pytest.mark.parametrize('seed', range(5))
def test_percentiles_are_the_exact_ones_rounded_up_to_a_bin(seed):
    rng = random.Random(seed)
    values = [rng.expovariate(1000.0) for _ in range(rng.randint(1, 20000))]
    histogram = LatencyHistogram(resolution=1e-5, limit=0.1)
    for value in values:
        histogram.append(value)
    assert len(histogram) == len(values)
    p50, p99, worst = histogram.percentiles(0.5, 0.99, 1.0)
    assert worst == max(values)
    for got, fraction in ((p50, 0.5), (p99, 0.99)):
        exact = nearest_rank(values, fraction)
        assert exact <= got <= exact + 1e-5 + 1e-12


def test_samples_beyond_the_limit_report_the_maximum():
    histogram = LatencyHistogram(resolution=1e-3, limit=0.01)
    for value in (0.001, 0.002, 5.0):
        histogram.append(value)
    assert histogram.percentiles(0.99, 1.0) == (5.0, 5.0)
    assert histogram.percentiles(0.0)[0] == pytest.approx(0.002)


def test_empty_is_nan_and_bad_bins_are_refused():
    assert all(math.isnan(x) for x in LatencyHistogram().percentiles(0.5, 0.99))
    with pytest.raises(ValueError, match='resolution'):
        LatencyHistogram(resolution=0.0)
