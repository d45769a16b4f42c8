"""Quadrotor message utilities: conversions, QoS table, bags, analysis and scenarios."""
