"""Experiments: one module per paper result, with its metrics and figures.

- ``force_tracking``: Table II and Fig. 3 (F/T vs tactile vs fused force feedback).
"""
