"""
The controller for N vehicles at once: one numpy array axis over vehicles (docs/BATCHED.md).

Owns the batched mixer, references and laws (lyapunov, fuzzy_lyapunov, lqr, pid, geometric,
and scalar_laws for table laws evaluated per distinct vehicle). Each is tested equal to its
scalar counterpart in quad_control.laws / quad_control.mixer. May import: numpy, quad_control's
scalar core, the pure top level of quad_msgs_util. Not quad_plant: the batched closed loop
lives in quad_control.simulation.
"""
