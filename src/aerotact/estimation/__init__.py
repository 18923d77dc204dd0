"""Estimation block: the vehicle state from mocap and IMU (``state``); the contact-force
fusion of F/T and tactile force comes with a later block."""
