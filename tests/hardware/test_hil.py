"""The push hardware-in-the-loop: the MuJoCo plant behind the Net F/T (RDT/UDP), MAVLink (UDP)
and frame-stream (TCP) protocols in one process, the onboard stack in this one; and the
hardware plant's safety layer on the bad inputs of the hardware issue.

A shortened mission (1.5 s of force control, no hover, a 5 cm stand-off: about 10 s flown), in
lock-step; two flights and one ``hw push`` of a second.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp

import numpy as np
import pytest
from typer.testing import CliRunner

from aerotact.cli.app import app
from aerotact.hardware.flight import hardware_config
from aerotact.hardware.hil import fly_hil

SHORT = {"onboard": {"mission": {"force_time_s": 1.5, "hover_s": 0.0, "standoff_m": 0.05}}, "sim": {"seed": 3}}


def _knn():
    from aerotact.datasets.force import generate_split
    from aerotact.perception.force import KnnEstimator

    sp, _ = generate_split(150, seed=11)
    est = KnnEstimator(k=10).fit(sp.features, sp.forces)
    est.test_rmse_xyz_n = (0.8, 0.8, 2.0)
    return est


def _fly_with_faults(conn, log: str) -> None:
    from aerotact.logs import FlightLog

    try:
        with FlightLog(log) as flog:
            r = fly_hil(hardware_config(SHORT), estimator=_knn(), log_=flog,
                        faults={"ft_short_at_s": 1.0, "ft_gap_at_s": 1.5, "frame_size_at_s": 2.0})
        conn.send(("ok", r))
    except BaseException as exc:  # the parent fails the fixture with it
        conn.send(("error", f"{type(exc).__name__}: {exc}"))


@pytest.fixture(scope="module")
def hil_flight(tmp_path_factory):
    """One HIL push with bad packets and a frame of another size on the way, its stack in a
    fresh interpreter (as on a vehicle: no kernel compiled by an earlier test)."""
    log = tmp_path_factory.mktemp("hil") / "flight.mcap"
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_fly_with_faults, args=(child, str(log)))  # not a daemon: it starts the vehicle's
    proc.start()
    try:
        if not parent.poll(300):
            pytest.fail("the HIL flight gave no result within 300 s")
        kind, r = parent.recv()
    finally:
        proc.join(30)
        if proc.is_alive():
            proc.kill()
    if kind != "ok":
        pytest.fail(f"the HIL flight failed: {r}")
    return r, log


def test_hil_push_flies_the_mission_through_the_protocols(hil_flight):
    r, _ = hil_flight
    assert r["mission_done"] and r["ended"] == "done" and not r["aborted"], r["abort_reason"]
    # every stream crossed the process boundary through its protocol
    assert r["netft_packets"] > 8000 and r["mavlink_setpoints"] > 2000 and r["tactile_frames"] > 200
    assert r["plant_counts"]["imu"] > 2000 and r["plant_counts"]["states"] > 2000
    # truth-based metrics from the vehicle process: the push held 5 N through the protocols
    assert math.isfinite(r["force_rmse_n"]) and r["force_rmse_n"] < 1.0 and r["pos_rmse_mm"] < 20.0
    assert r["contact_time_s"] == pytest.approx(1.5, abs=0.1)
    # lock-step: a setpoint acts one control period after the state it answers (to the ms stamp)
    assert r["latency"]["setpoint_age_sim_s"]["median"] == pytest.approx(1 / 300, abs=1.1e-3)
    assert 0 < r["real_time_factor"] < 50
    # the stack's kernels were ready before it armed: none compiled (a stall) in flight
    assert r["warmed_up"] and r["compiled_in_flight"] == {}
    tick = r["latency"]["stack_tick_compute_s"]
    assert abs(tick["n"] - (r["flight_s"] * 300 + 1)) <= 3 and tick["period_s"] == 1 / 300  # one a control tick
    assert 0 < tick["median"] <= tick["p95"] <= tick["max"]
    assert 0 <= tick["over_period"] < tick["n"]


def test_bad_packets_and_a_frame_of_another_size_are_named_and_flown_through(hil_flight):
    r, _ = hil_flight
    kinds = {(f["stream"], f["kind"]) for f in r["faults"]}
    assert {("ft", "short"), ("ft", "garbled"), ("ft", "wrong_header"), ("ft", "gap"), ("tactile", "frame_size")} <= kinds
    nd = r["netft"]
    assert nd["short"] == 1 and nd["garbled"] == 1 and nd["wrong_header"] == 1 and nd["lost"] == 1
    assert r["lost_packets"] == 4
    assert r["camera"]["faults"] == {"frame_size": 1}
    gap = next(f for f in r["faults"] if f["kind"] == "gap")
    assert "sequence gap" in gap["what"] and 1.0 < gap["t"] < 3.0


def test_the_stack_log_keeps_the_flight_without_truth(hil_flight):
    from aerotact.logs import read_log

    r, log = hil_flight
    d = read_log(log, images=False)
    assert len(d.vehicle) > 500 and d.topics["/gelsight/image"].count > 50
    assert "/force/true" not in d.topics  # the stack has no ground truth to log
    assert "FORCE" in set(d.mode.phase) and any("hardware fault (ft, short)" in e["text"] for e in d.events)


def test_a_silent_link_and_a_sensor_error_make_the_stack_retreat_then_the_failsafe_lands(tmp_path):
    from aerotact.logs import FlightLog, read_log

    log = tmp_path / "flight.mcap"
    with FlightLog(log) as flog:
        r = fly_hil(hardware_config(SHORT), estimator=_knn(), log_=flog, handover_s=0.3, linger_s=3.0, silence_s=1.0,
                    faults={"ft_status_at_s": 1.0, "mute_mavlink_at_s": 2.0})
    assert not r["mission_done"] and r["ended"] == "handover"
    kinds = {(f["stream"], f["kind"]) for f in r["faults"]}
    assert ("ft", "status") in kinds and ("state", "silent") in kinds
    # the status error drops the F/T's records: it goes stale and the fused source degrades
    events = r["mission"]["supervisor_events"]
    assert any(e["stream"] == "ft" and "stale" in e["what"] and e["response"] == "degrade to tactile" for e in events)
    assert r["mission"]["phase"] == "RETREAT" and "MAVLink link" in r["abort_reason"] and "silent" in r["abort_reason"]
    assert r["netft"]["status_errors"] > 0 and r["plant_counts"]["ft_dropped_status"] > 0
    # the autopilot's failsafe took over when the stack's setpoints stopped
    assert any("offboard loss" in e and "AUTO.LAND" in e for _, e in r["autopilot"]["events"])
    d = read_log(log, images=False)  # what came before the faults is kept
    assert d.vehicle.t[-1] > 2.0 and any("silent" in e["text"] for e in d.events)


def test_hw_push_on_the_emulators_has_no_truth_metrics():
    from aerotact.config import dump_config
    from aerotact.hardware.hil_vehicle import run_vehicle

    cfg = hardware_config(SHORT)
    layer = __import__("yaml").safe_load(dump_config(cfg))
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=run_vehicle, args=(child, layer, 3, None), daemon=True)
    proc.start()
    try:
        model = _model_file()
        assert parent.poll(60)
        ports = parent.recv()["ports"]
        res = CliRunner().invoke(app, [
            "hw", "push", "--camera", f"tcp://127.0.0.1:{ports['frames']}", "--netft", "127.0.0.1",
            "--netft-port", str(ports["netft"]), "--counts-per-force", "1000000", "--counts-per-torque", "1000000",
            "--mavlink", f"udpout:127.0.0.1:{ports['mavlink']}", "--pacing", "lockstep", "--max-s", "1.0",
            "--force-model", str(model), "--json"])
        assert res.exit_code == 0, res.output
        js = json.loads(res.stdout)
        assert js["force_rmse_n"] is None and js["pos_rmse_mm"] is None and "no ground truth" in js["truth"]
        assert js["netft_packets"] > 300 and js["mavlink_setpoints"] > 250 and js["tactile_frames"] > 20
        assert js["flight_s"] == pytest.approx(1.0, abs=0.01) and js["ended"] == "duration"
    finally:
        parent.send("stop")
        parent.poll(30)
        proc.join(10)
        if proc.is_alive():
            proc.kill()


_MODEL: list = []


def _model_file():
    """A small kNN force model file (the CLI loads its model from a file)."""
    if not _MODEL:
        import tempfile
        from pathlib import Path

        from aerotact.datasets.force import generate_dataset, load_dataset, save_dataset
        from aerotact.perception.evaluate import train_force_model

        d = Path(tempfile.mkdtemp(prefix="aerotact-hil-"))
        save_dataset(generate_dataset(60, 15, seed=2), d / "force.h5")
        train_force_model(load_dataset(d / "force.h5"), "knn", d / "knn.force", str(d / "force.h5"))
        _MODEL.append(d / "knn.force")
    return _MODEL[0]


def test_the_plant_does_not_arm_while_a_stream_is_dead(tmp_path):
    import cv2

    from aerotact.hardware.camera import open_source
    from aerotact.hardware.mavlink import PX4Link
    from aerotact.hardware.netft import NetFTClient
    from aerotact.hardware.plant import HardwarePlant, StreamsDead

    cv2.imwrite(str(tmp_path / "f000.png"), np.zeros((240, 320, 3), np.uint8))
    cam = open_source(str(tmp_path))
    ft = NetFTClient("127.0.0.1", 9, 1e6, 1e6)      # nobody answers on the discard port
    plant = HardwarePlant(cam, ft, None, 300, "realtime")
    plant.link = PX4Link("udpout:127.0.0.1:9", clock=plant.link_clock, start=True)
    try:
        with pytest.raises(StreamsDead, match=r"not arming: no heartbeat, state, imu, ft within 0.3 s"):
            plant.start(timeout_s=0.3)
    finally:
        plant.close()
