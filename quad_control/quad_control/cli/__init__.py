"""
The command-line tools of quad_control: setpoint, trajectory, run_scenario, certify, ...

Also fuzzy_convert, replay, tune and monte_carlo. Thin verbs: parse (quad_msgs_util.cli.parser),
call the core, print one line per result. run_scenario and certify import the simulator through
quad_control.simulation, tune and monte_carlo through quad_control.study; setpoint, trajectory,
replay and fuzzy_convert need none.
"""
