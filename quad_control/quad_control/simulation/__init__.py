"""
Plant and controller run together: in-process closed loops, scenarios, the scenario runner.

With quad_control.study, the only part of quad_control that imports quad_plant (and
cli.run_scenario and cli.certify, which drive it): closed_loop and batched_closed_loop
(in-process runs), closed_loop_bag (an in-process run written as a bag), scenario (scenario
files), scenario_runner (the real nodes over DDS), attitude_sim (both nodes in one process) and
launch_overrides (its parameters under launch). A controller on a real vehicle needs none of it
(tests/integration/test_controller_without_plant.py).
"""
