"""Per-frame latency of the tactile force path: tracking, and tracking + feature + force.

A thin wrapper over ``aerotact bench --only tracking,force``: every registered estimator
(knn, knn_weighted, ridge, mlp) fitted on the fly on a few hundred simulated presses, or a
trained model given with ``--force-model`` for its kind. Run:
``python benchmarks/force_pipeline.py [--force-model MODEL.force] [--repeat N]``.
"""

from __future__ import annotations

import sys

from aerotact.cli import app

if __name__ == "__main__":
    app(["bench", "--only", "tracking,force", "--json", *sys.argv[1:]])
