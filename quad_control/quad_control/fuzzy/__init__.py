"""
Pure-Python Mamdani fuzzy engine with an exact centroid, and fuzzy systems as YAML data.

Public API::

    from quad_control.fuzzy import load_fuzzy_controller_file, FuzzySystem, FuzzySystemError
    systems = load_fuzzy_controller_file(default_fuzzy_file())   # {'roll', 'pitch', 'yaw'}
    u1 = systems['roll'].evaluate(e, e_dot)
    u1, fired = systems['roll'].evaluate_detailed(e, e_dot)     # fired False: midpoint output
"""

from quad_control.fuzzy.engine import FuzzySystem, Variable
from quad_control.fuzzy.errors import FuzzySystemError
from quad_control.fuzzy.membership import gaussmf, make_membership, smf, trapmf, trimf, zmf
from quad_control.fuzzy.rules import parse_rule, Rule
from quad_control.fuzzy.system_file import (default_fuzzy_file, load_fuzzy_controller_file,
                                            load_fuzzy_systems, parse_fuzzy_systems)

__all__ = [
    'FuzzySystem', 'FuzzySystemError', 'Rule', 'Variable', 'default_fuzzy_file', 'gaussmf',
    'load_fuzzy_controller_file', 'load_fuzzy_systems', 'make_membership', 'parse_fuzzy_systems',
    'parse_rule', 'smf', 'trapmf', 'trimf', 'zmf',
]
