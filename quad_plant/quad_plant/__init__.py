"""
Quadrotor plant: rigid body, integrator, simulation loop, supervision, realism, and the plant node.

The vehicle model it shares with the controller (propeller, motor, vehicle file) lives in
quad_msgs_util; what only a simulator needs lives here.
"""
