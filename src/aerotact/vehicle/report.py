"""Summary of the vehicle model: the numbers ``aerotact vehicle`` prints."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from aerotact.vehicle.allocation import Allocator
from aerotact.vehicle.params import VehicleModel

__all__ = ["vehicle_summary", "wrench_range"]


def wrench_range(model: VehicleModel, row: int, baseline: np.ndarray) -> tuple[float, float]:
    """Smallest and largest wrench component ``row`` reachable within the thrust bounds while
    every other component equals ``baseline``: two linear programs over the rotor thrusts."""
    B = model.B
    others = [i for i in range(6) if i != row]
    bounds = [(model.thrust_min_n, model.thrust_max_n)] * model.n_rotors
    out = []
    for sign in (1.0, -1.0):
        res = linprog(sign * B[row], A_eq=B[others], b_eq=baseline[others], bounds=bounds,
                      method="highs")
        out.append(float(B[row] @ res.x) if res.status == 0 else float("nan"))
    return out[0], out[1]


def vehicle_summary(model: VehicleModel, gravity: float = 9.81) -> dict:
    """Mass, inertia, ``B``, its rank and condition number, hover thrusts and wrench limits.

    Every rotor axis points upwards, so no force or moment is reachable with zero total
    thrust: the limits are taken about hover. ``force_range_n[i]`` and ``moment_range_nm[i]`` are
    the [min, max] of one body-axis component while the others keep their hover values (level,
    weight carried, zero moment); for ``Fz`` the lateral force and moments stay zero.
    ``max_force_n`` and ``max_moment_nm`` are, per axis, the magnitude reachable in both
    directions (the smaller of the two ends; for ``Fz`` the largest upward force).
    """
    alloc = Allocator(model)
    hover = alloc.hover_thrusts(gravity=gravity)
    W = np.array([0.0, 0.0, model.mass_kg * gravity, 0.0, 0.0, 0.0])
    ranges = [wrench_range(model, i, W) for i in range(6)]
    max_f = [min(-ranges[i][0], ranges[i][1]) for i in range(2)] + [ranges[2][1]]
    max_m = [min(-ranges[i][0], ranges[i][1]) for i in range(3, 6)]
    return {
        "name": model.config.name,
        "mass_kg": model.mass_kg,
        "inertia_kgm2": model.inertia_kgm2.tolist(),
        "com_offset_m": model.com_design_m.tolist(),
        "allocation_matrix": model.B.tolist(),
        "rank": int(np.linalg.matrix_rank(model.B)),
        "condition_number": float(np.linalg.cond(model.B)),
        "hover_thrust_n": hover.tolist(),
        "hover_speed_rad_s": model.thrust_to_speed(hover).tolist(),
        "thrust_bounds_n": [model.thrust_min_n, model.thrust_max_n],
        "max_force_n": max_f,
        "max_moment_nm": max_m,
        "force_range_n": [list(r) for r in ranges[:3]],
        "moment_range_nm": [list(r) for r in ranges[3:]],
        "tip_position_m": model.tip_pos_m.tolist(),
        "ft_position_m": model.ft_pos_m.tolist(),
    }
