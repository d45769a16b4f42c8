"""
Quadrotor attitude control: laws, fuzzy engine, mixer, references, input guard, controller node.

Needs no simulator: nothing here imports quad_plant except quad_control.simulation and the two
CLIs that drive it (cli.run_scenario, cli.certify). Subpackages: ``laws``, ``fuzzy``, ``batched``,
``simulation``, ``cli``.
"""
