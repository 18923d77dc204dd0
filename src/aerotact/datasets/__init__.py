"""Datasets: generation (simulated rigs), storage (HDF5) and loaders (simulated and real).

- ``force``: force-calibration data (marker feature -> contact force), the paper's
  tabletop rig in simulation and real recordings (frames + CSV of forces).
- ``texture``: texture-classification frames (7 classes incl. ``none``) from the simulated
  sensor, JPEG in HDF5, train/val/test with disjoint seeds; real data in an ImageFolder tree.
"""
