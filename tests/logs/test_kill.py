"""Logs of processes killed with SIGKILL: what the ``mcap`` readers and ``read_log`` get back.

A fake flight (``fake_flight.py``: a push flight's topics at their real rates, 4x real time)
runs in a subprocess and is killed after a while; its stdout says what it had logged by then.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from aerotact.config import load_config
from aerotact.logs import read_log, recover_log
from aerotact.logs.progress import Progress

from .kill import run_and_kill

FAKE = Path(__file__).with_name("fake_flight.py")
FLUSH_S = 1.0  # FlightLog's default flush_every_s [s of sim time]


def fly_and_kill(path: Path, after_s: float, *extra: str) -> tuple[float, int]:
    """Run the fake flight, SIGKILL it ``after_s`` wall seconds after its first tick; the
    (sim time, messages) it had logged by its last record tick."""
    lines, _ = run_and_kill([str(FAKE), str(path), *extra], after_s)
    t, n = lines[-1].split()
    return float(t), int(n)


def count(messages) -> tuple[int, float]:
    n, t_last = 0, 0.0
    for _, _, m in messages:
        n += 1
        t_last = max(t_last, m.log_time * 1e-9)
    return n, t_last


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """Two flights killed 1 and 3 s (wall) after their first tick, each with its progress file:
    {after_s: (path, t, n)}."""
    d = tmp_path_factory.mktemp("killed")
    return {s: (d / f"k{s}.mcap", *fly_and_kill(d / f"k{s}.mcap", s, "--progress", str(d / f"k{s}.json")))
            for s in (1.0, 3.0)}


def test_the_mcap_readers_read_a_killed_log_to_its_last_flush(killed):
    counts = {}
    for after_s, (path, t_logged, n_logged) in killed.items():
        with open(path, "rb") as f:  # the seeking reader: no summary, so it scans the file
            r = make_reader(f, validate_crcs=True)
            assert r.get_summary() is None
            n, t_last = count(r.iter_messages())
        with open(path, "rb") as f:  # the non-seeking reader, every chunk's CRC checked
            assert count(NonSeekingReader(f, validate_crcs=True).iter_messages()) == (n, t_last)
        d = read_log(path)
        assert d.truncated and d.truncated_reason.startswith("no summary") and d.n_messages == n
        # everything up to the last flush: at most a flush interval of sim time is lost (t_last
        # comes from integer nanoseconds times 1e-9: 4.01 s reads 4.010000000000001 where a kill
        # found all that was logged flushed)
        assert 0 < n <= n_logged and t_logged - FLUSH_S - 0.02 <= t_last <= t_logged + 1e-9
        # no gap: every record tick up to the last one read
        np.testing.assert_allclose(d.vehicle.t, np.arange(len(d.vehicle)) * 0.01, atol=1e-9)
        assert d.attachments["config.yaml"] == b"fake: push\n"  # attached as the flight began
        # a chunk per second of sim time and per phase change, each with its CRC
        with open(path, "rb") as f:
            chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
        assert len(chunks) >= int(t_last / FLUSH_S) and all(c.uncompressed_crc for c in chunks)
        # the progress file tells what a flush (the last, or one less than a wall second before
        # it) put on the disk: all of it is read
        prog = json.loads(path.with_suffix(".json").read_text())
        at_flushes = np.cumsum([sum(isinstance(r, Message) for r in breakup_chunk(c)) for c in chunks])
        assert prog["state"] == "flying" and prog["messages"] in at_flushes
        assert t_last - prog["t_sim_s"] <= 4.0 * Progress.EVERY_WALL_S + FLUSH_S + 0.02  # 4x real time
        assert [p["phase"] for p in prog["phases"]] == ["TAKEOFF", "APPROACH", "FORCE"][:len(prog["phases"])]
        # recovered: a complete file, its summary counting the same messages
        rec = recover_log(path, path.with_suffix(".fixed.mcap"))
        assert rec.ends == "provisional end" and rec.messages == n and rec.lost_bytes == 0
        with open(path.with_suffix(".fixed.mcap"), "rb") as f:
            assert make_reader(f).get_summary().statistics.message_count == n
        counts[after_s] = n
    assert counts[3.0] > counts[1.0] * 1.5  # the log grows with the time before the kill


def test_a_killed_flight_leaves_its_config_progress_and_log(tmp_path):
    """``aerotact fly hover --out DIR`` killed mid-flight: config.yaml and progress.json are
    there from the start, and the log reads directly to what progress.json says."""
    out = tmp_path / "run"
    cli = "import sys; from aerotact.cli import main; sys.argv[0] = 'aerotact'; main()"

    def flown_a_second(_) -> bool:
        # the account is replaced whole (os.replace), so a read sees one version or the other;
        # waiting for its first sim second, not a fixed wall time, keeps a cold start (numba
        # compiling on a fresh clone) from being killed before it flew a second
        try:
            return json.loads((out / "progress.json").read_text())["t_sim_s"] > 1.0
        except (FileNotFoundError, KeyError):
            return False

    run_and_kill(["-c", cli, "fly", "hover", "--duration", "120", "--seed", "2", "--out", str(out)], 0.5,
                 started=flown_a_second)
    assert load_config(out / "config.yaml").sim.seed == 2  # written as the flight began
    assert not (out / "metrics.json").exists()  # the flight did not end
    prog = json.loads((out / "progress.json").read_text())
    assert prog["log"] == "flight.mcap" and prog["state"] == "flying" and prog["t_sim_s"] > 1.0
    with open(out / "flight.mcap", "rb") as f:
        n, t_last = count(make_reader(f, validate_crcs=True).iter_messages())
    # written at a flush, a wall second behind at most (t_last: integer ns times 1e-9, 1 ulp off)
    assert n >= prog["messages"] and prog["t_sim_s"] <= t_last + 1e-9
    d = read_log(out / "flight.mcap")
    (tmp_path / "attached.yaml").write_bytes(d.attachments["config.yaml"])
    assert d.truncated and load_config(tmp_path / "attached.yaml") == load_config(out / "config.yaml")
