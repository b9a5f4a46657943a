"""Setpoint sources, waves and the HIL sea model."""
