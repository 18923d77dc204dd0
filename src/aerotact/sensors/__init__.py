"""Simulated sensors. Each declares its own rate, latency and noise and turns ground truth
from ``world`` into the readings a real device would give: ``mocap`` (pose), ``imu`` (gyro and
accelerometer); the F/T sensor and the GelSight camera come with later blocks."""
