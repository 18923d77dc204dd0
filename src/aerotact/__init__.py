"""aerotact: aerial interaction with tactile sensing (fully-actuated hexarotor + GelSight)."""

__version__ = "0.1.0"
