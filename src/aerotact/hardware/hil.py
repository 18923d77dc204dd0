"""``fly_hil``: the push, hardware-in-the-loop: the MuJoCo plant behind the Net F/T, MAVLink and
frame-stream protocols in one process, the onboard stack in another (this one), connected only
through UDP (RDT), MAVLink over UDP and the frame stream over TCP, all on 127.0.0.1.

Lock-step (``HardwarePlant`` pacing ``lockstep``, ``HilAutopilot``): the emulator steps one
control period per setpoint of the stack, and the stack ticks on each new state of the
autopilot, so simulation time advances only as fast as both compute. On a loaded machine a
paced run (each side on the wall clock) would mean whatever the scheduler did to it that
second; a lock-step run is the same flight however slowly it runs, and its real-time factor
says how far from real time it is. What the protocols do to the flight is still there: the
stack's setpoint reaches the autopilot one control period after the state it answers (as on a
real vehicle, where the computation and the link take that time), the F/T arrives as RDT
records at its own rate, the frames as a stream, every value through its wire format (int32
counts, float32 MAVLink fields, uint8 pixels).

Metrics need ground truth, which stays in the vehicle process: after the flight it returns the
true push and position at each control tick through its control pipe, and they are joined to the
stack's record on the simulation clock (``sim.metrics.push_metrics``, the same definitions as
``aerotact fly push``).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import time

import numpy as np

__all__ = ["fly_hil", "hil_metrics"]


def _join_wall(sent: dict, received: dict) -> list[float]:
    return [received[k] - sent[k] for k in received if k in sent]


def hil_metrics(flight, truth: np.ndarray, config) -> dict:
    """The push metrics of a HIL flight: the stack's record joined to the vehicle's truth
    (``truth`` (n, 5): sim time, true push, true position) on the simulation clock."""
    from aerotact.sim.metrics import push_metrics

    d = flight.data
    t_sim = d["t"] + flight.t_zero_link_s
    ts = truth[:, 0]
    data = {"t": d["t"], "push_used": d["push_used"], "p_ref": d["p_ref"],
            "push_true": np.interp(t_sim, ts, truth[:, 1]),
            "p": np.stack([np.interp(t_sim, ts, truth[:, 2 + i]) for i in range(3)], axis=1)}
    ob = config.onboard
    return push_metrics(data, ob.force.F_ref_n, ob.force_source, flight.mission)


def fly_hil(config, *, estimator=None, texture=None, log_=None, faults: dict | None = None,
            max_s: float | None = None, handover_s: float = 1.0, timeout_s: float = 60.0,
            linger_s: float = 0.0, silence_s: float = 3.0) -> dict:
    """Fly the push of ``config`` (``hardware_config``: autopilot state, attitude + thrust out)
    hardware-in-the-loop; the result dict of ``aerotact hil push`` (``mission_done``,
    ``force_rmse_n``, ``pos_rmse_mm``, ``netft_packets``, ``mavlink_setpoints``,
    ``tactile_frames``, ``lost_packets``, and the rest: timings, latencies, faults).

    ``faults``: test faults of the vehicle process (``hil_vehicle.run_vehicle``). ``linger_s``:
    wall time the vehicle runs on after the stack stops (its failsafe's account is in
    ``autopilot.events``). ``silence_s``: wall time without an autopilot state after which the
    stack calls the link silent; longer than a vehicle's 1 s, since in lock-step the stack waits
    for an emulator that shares the machine (and compiles its simulator's kernels on first use,
    e.g. at the first contact), which is slowness, not a dead link.
    """
    from aerotact.config import dump_config
    from aerotact.hardware.flight import fly_hardware, open_plant
    from aerotact.hardware.hil_vehicle import run_vehicle

    layer = __import__("yaml").safe_load(dump_config(config))
    ctx = mp.get_context("spawn")  # a fresh interpreter: nothing of this process's state is shared
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=run_vehicle, args=(child, layer, config.sim.seed, faults), name="aerotact-hil-vehicle",
                       daemon=True)
    wall0 = time.perf_counter()
    proc.start()
    plant = None
    try:
        if not parent.poll(timeout_s):
            raise RuntimeError(f"the HIL vehicle process did not start within {timeout_s:g} s")
        hello = parent.recv()
        if "error" in hello:
            raise RuntimeError(f"the HIL vehicle process failed to start: {hello['error']}")
        ports = hello["ports"]
        plant = open_plant(config, f"tcp://127.0.0.1:{ports['frames']}", "127.0.0.1", ports["netft"],
                           f"udpout:127.0.0.1:{ports['mavlink']}", pacing="lockstep", counts_per_force=1_000_000,
                           counts_per_torque=1_000_000, prestream_s=0.25, silence_s=silence_s)
        flight = fly_hardware(config, plant, estimator=estimator, texture=texture, log_=log_, max_s=max_s,
                              handover_s=handover_s)
        sp_sent = dict(plant.sp_wall)
        ft_recv = dict(plant.ft_wall)
        st_recv = dict(plant.state_wall)
        fr_recv = dict(plant.frame_wall)
        time.sleep(linger_s)
        parent.send("stop")
        if not parent.poll(timeout_s):
            raise RuntimeError(f"the HIL vehicle process did not report within {timeout_s:g} s")
        veh = parent.recv()
    finally:
        if plant is not None:
            plant.close()
        proc.join(timeout=10.0)
        if proc.is_alive():
            proc.kill()
    wall = time.perf_counter() - wall0
    m = hil_metrics(flight, veh["truth"], config)
    vc, tm = veh["counters"], veh["timing"]
    nd = flight.devices["netft"]
    sim_s = float(flight.data["t"][-1]) if len(flight.data["t"]) else 0.0
    lost = int(nd["lost"] + nd["short"] + nd["garbled"] + nd["wrong_header"])
    from aerotact.hardware.flight import _stats

    latency = {
        "setpoint_age_sim_s": _stats(tm["sp_ages_s"]),
        "setpoint_wall_s": _stats(_join_wall(sp_sent, tm["sp_wall"])),
        "ft_wall_s": _stats(_join_wall(tm["ft_wall"], ft_recv)),
        "state_wall_s": _stats(_join_wall(tm["state_wall"], st_recv)),
        "frame_wall_s": _stats(_join_wall(tm["frame_wall"], fr_recv)),
        **{f"stack_{k}": v for k, v in flight.latency.items()},
    }
    return {
        "mission_done": flight.ended == "done" and flight.mission.get("phase") == "DONE",
        "force_rmse_n": m["force_rmse_n"], "pos_rmse_mm": m["pos_rmse_mm"],
        "netft_packets": int(nd["packets"]), "mavlink_setpoints": int(vc.get("setpoints_received", 0)),
        "tactile_frames": int(flight.counts["frames"]), "lost_packets": lost,
        "ended": flight.ended, "aborted": m["aborted"], "abort_reason": m["abort_reason"],
        "force_overshoot_n": m["force_overshoot_n"], "contact_time_s": m["contact_time_s"],
        "flight_s": sim_s, "wall_s": wall, "flight_wall_s": flight.wall_s,
        "real_time_factor": sim_s / flight.wall_s if flight.wall_s > 0 else math.inf,
        "pacing": "lockstep", "latency": latency, "faults": flight.faults, "stale_messages": flight.stream_log,
        "plant_counts": flight.counts, "netft": nd, "camera": flight.devices["camera"],
        "mavlink_link": flight.devices["mavlink"], "warmed_up": flight.warmed_up,
        "compiled_in_flight": flight.compiled_in_flight,
        "autopilot": {k: vc[k] for k in vc if k not in ("received",)}, "mission": flight.mission,
        "truth_metrics": "computed in the vehicle process's ground truth, joined after the flight",
    }
