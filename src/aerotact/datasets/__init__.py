"""Datasets: generation (simulated rigs), storage (HDF5) and loaders (simulated and real).

- ``force``: force-calibration data (marker feature -> contact force), the paper's
  tabletop rig in simulation and real recordings (frames + CSV of forces).
"""
