"""
The command-line tools of quad_control: setpoint, trajectory, run_scenario, certify, fuzzy_convert.

Thin verbs: parse (quad_msgs_util.cli.parser), call the core, print one line per result. Only
run_scenario and certify import the simulator (through quad_control.simulation).
"""
