"""What a push flight's log keeps when the flight is killed with SIGKILL, at several moments.

For each ``--kill-after`` S: a push flight (as ``aerotact fly push``: the scenario's config,
the given force model, seed 0) runs in a child process, logging to ``flight.mcap`` with its
``progress.json``; the child prints, before each record tick, the sim time and the messages
logged so far on stdout (a ``FlightLog`` that counts). S wall seconds after its first tick
it gets SIGKILL. Then the file is read directly with the ``mcap`` readers (the seeking
``make_reader`` and ``NonSeekingReader(validate_crcs=True)``) and with ``read_log``, and
rewritten with ``recover_log``. Reported per kill: messages written (the child's last line)
and the sim time they reached, messages read directly and after recovery, the chunks
recovered, and the tail lost (messages and sim seconds). ``--pace 1`` holds the flight to
real time (a person watching it live); without it, it runs as fast as it computes.
``--src`` runs the flight on another source tree (a baseline), read with this one.

    python benchmarks/log_kill_recovery.py --force-model M.force --kill-after 2 4 6 8
    python benchmarks/log_kill_recovery.py --force-model M.force --kill-after 5 10 20 --pace 1
    python benchmarks/log_kill_recovery.py --force-model M.force --src /tmp/base/src

Prints one JSON object on stdout; progress on stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from tests.logs.kill import SRC, run_and_kill  # noqa: E402  (the kill tests' helper)

_CHILD = """
import inspect
import sys
from pathlib import Path
from aerotact.logs import FlightLog
from aerotact.onboard.build import load_force_estimator
from aerotact.sim import fly
from aerotact.sim.scenarios import scenario_config

out, model, pace = Path(sys.argv[1]), sys.argv[2], (float(sys.argv[3]) if sys.argv[3] != "none" else None)


class Counting(FlightLog):
    def vehicle(self, t, *a, **k):  # the first call of a record tick: what came before it
        sys.stdout.write(f"{t!r} {sum(self.counts.values())}\\n")
        sys.stdout.flush()
        super().vehicle(t, *a, **k)


cfg = scenario_config("push", {"onboard": {"tactile": {"force_model": model}}, "sim": {"seed": 0}})
est = load_force_estimator(model)
# a source tree from before progress files (--src) logs without one
kw = {"progress_path": out / "progress.json"} if "progress_path" in inspect.signature(FlightLog).parameters else {}
with Counting(out / "flight.mcap", pace=pace, **kw) as log:
    fly("push", cfg, estimator=est, log=log)
"""


def kill_one(out: Path, model: str, after_s: float, pace: float | None, src: Path) -> dict:
    from mcap.reader import NonSeekingReader, make_reader

    from aerotact.logs import read_log, recover_log

    lines, finished = run_and_kill(["-c", _CHILD, str(out), model, "none" if pace is None else str(pace)], after_s,
                                   src)
    t_w, n_w = lines[-1].split()
    t_w, n_w = float(t_w), int(n_w)
    path = out / "flight.mcap"
    res = {"kill_after_s": after_s, "finished_before_the_kill": finished, "written": n_w, "written_t_s": t_w}
    for name, reader in (("direct_make_reader", lambda f: make_reader(f, validate_crcs=True)),
                         ("direct_non_seeking", lambda f: NonSeekingReader(f, validate_crcs=True))):
        try:
            with open(path, "rb") as f:
                res[name] = sum(1 for _ in reader(f).iter_messages())
        except Exception as exc:  # no footer at the end, or the kill landed inside a flush's write
            res[name] = f"{type(exc).__name__}: {exc}"
    d = read_log(path)
    res["read_log"], res["read_log_truncated"] = d.n_messages, d.truncated_reason
    rec = recover_log(path, out / "fixed.mcap")
    prog = out / "progress.json"
    res.update(recovered=rec.messages, recovered_chunks=rec.chunks, ends=rec.ends, lost_bytes=rec.lost_bytes,
               progress_messages=json.loads(prog.read_text())["messages"] if prog.exists() else None)
    t_r = rec.t_end_s if rec.t_end_s is not None else 0.0
    res["read_t_s"] = round(t_r, 3)
    res["lost_messages"] = n_w - rec.messages
    res["lost_tail_s"] = round(t_w - t_r, 3)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--force-model", required=True, help="a .force model (aerotact train force)")
    ap.add_argument("--kill-after", type=float, nargs="+", default=[2.0, 4.0, 6.0, 8.0],
                    help="wall seconds after the flight's first record tick")
    ap.add_argument("--pace", type=float, default=None, help="hold the flight to this multiple of real time")
    ap.add_argument("--src", type=Path, default=SRC,
                    help="the source tree the flight runs on (e.g. a baseline's src); read with this one")
    a = ap.parse_args()
    runs = []
    for s in a.kill_after:
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(kill_one(Path(tmp), str(Path(a.force_model).resolve()), s, a.pace, a.src.resolve()))
        print(json.dumps(runs[-1]), file=sys.stderr)
    print(json.dumps({"src": str(a.src), "pace": a.pace, "load_average": os.getloadavg()[0], "runs": runs}, indent=1))


if __name__ == "__main__":
    main()
