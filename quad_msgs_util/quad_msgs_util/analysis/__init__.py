"""
Bag analysis (pure Python, no rclpy): time series, metrics, figures and reports.

The scenario runner calls :func:`analyze_bags`; the pieces are importable one by one.
"""

from quad_msgs_util.analysis.bag_series import BagReadError, BagSeries, read_bag_series, Series
from quad_msgs_util.analysis.report import analyze_bag, analyze_bags, analyze_series

__all__ = [
    'BagReadError', 'BagSeries', 'Series', 'analyze_bag', 'analyze_bags', 'analyze_series',
    'read_bag_series',
]
