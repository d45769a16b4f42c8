"""Quadrotor plant: aerodynamics, motors, rigid body, integrator and simulation loop."""
