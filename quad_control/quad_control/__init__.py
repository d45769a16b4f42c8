"""
Quadrotor attitude control: laws, fuzzy engine, mixer, references, input guard, controller node.

Needs no simulator: nothing here imports quad_plant except quad_control.simulation,
quad_control.study and the CLIs that drive them (cli.run_scenario, cli.certify, through study
cli.tune and cli.monte_carlo). Subpackages: ``laws``, ``fuzzy``, ``batched``, ``simulation``,
``study``, ``cli``, ``examples``.
"""
