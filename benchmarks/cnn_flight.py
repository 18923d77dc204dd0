"""Where the one-core CNN push's wall time goes: the network, its input, and what it does to the loop.

The bench's ``push_texture_int8`` flies the push with the int8 texture network (120 x 160, one
thread, synchronous) on every camera frame. This flies, in ``--rounds`` rounds, three flights of
the same push (ideal plant, fused force, the bench's 300-press kNN, seed ``--seed``):

- ``plain``: no texture network (the bench's ``push``);
- ``network``: the int8 network on every frame (the bench's ``push_texture_int8``);
- ``stand_in``: the network's call replaced by a busy wait of the network's own median time in
  the ``network`` flight before it, returning that flight's likelihoods in order (the same flight,
  checked on the recorded positions and texture beliefs). The wait touches no data, so the rest
  of this flight against the ``network`` flight's separates what the network's memory traffic
  costs the loop from what a pause of that length costs it.

A clock is kept around the network's call (``OnnxTextureModel.predict_input``), its input
(``preprocess``: resize and reference difference) and the recogniser's whole update. ``rest`` is
the flight's wall time less the recogniser; ``rest_over_plain`` is its median ratio to the same
round's plain flight. Then the network is timed hot on the flight's own inputs, and, with
``--ort-profile``, onnxruntime's profiler gives each operator type's time and each
convolution's rate (multiply-adds per second from its shapes). Prints one JSON object (medians
over the rounds)::

    OMP_NUM_THREADS=1 taskset -c 1 python benchmarks/cnn_flight.py [--rounds 3] [--ort-profile]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _conv_reduction(path: str) -> dict[str, int]:
    """Each convolution's multiply-adds per output value (C_in / group x k_h x k_w), by node name,
    from the quantised graph's weights (onnxruntime prepacks them, so its profile has no shape)."""
    import numpy as np
    import onnx

    g = onnx.load(path).graph
    inits = {i.name: list(i.dims) for i in g.initializer}
    made_by = {o: n for n in g.node for o in n.output}
    out = {}
    for n in g.node:
        if n.op_type != "Conv":
            continue
        w = made_by.get(n.input[1])
        dims = inits.get(w.input[0] if w is not None and w.op_type == "DequantizeLinear" else n.input[1])
        if dims:
            out[n.name] = int(np.prod(dims[1:]))
    return out


def _ort_profile(path: str, inputs: list, reps: int) -> dict:
    """Per operator type [us a run] and per convolution [us, GMAC/s] from onnxruntime's profiler,
    over ``reps`` passes of ``inputs`` on one thread."""
    import numpy as np
    import onnxruntime as ort

    from aerotact.perception.texture.runtime import session_options

    with tempfile.TemporaryDirectory() as tmp:
        so = session_options(1)
        so.enable_profiling = True
        so.profile_file_prefix = str(Path(tmp) / "ort")
        s = ort.InferenceSession(Path(path).read_bytes(), so, providers=["CPUExecutionProvider"])
        for _ in range(reps):
            for x in inputs:
                s.run(None, {"x": x})
        events = json.loads(Path(s.end_profiling()).read_text())
    runs = reps * len(inputs)
    reduction = _conv_reduction(path)
    by_op: dict[str, float] = {}
    convs: dict[str, dict] = {}
    for e in events:
        if e.get("cat") != "Node" or not e["name"].endswith("_kernel_time"):
            continue
        op, args = e["args"].get("op_name", "?"), e["args"]
        by_op[op] = by_op.get(op, 0.0) + e["dur"] / runs
        if op == "QLinearConv":
            name = e["name"][: -len("_kernel_time")].rsplit("_token_", 1)[0]  # onnxruntime's fused node
            c = convs.setdefault(name, {"us": 0.0})
            c["us"] += e["dur"] / runs
            out = [list(d.values())[0] for d in args.get("output_type_shape", [])]
            if out and name in reduction:
                c["macs"] = int(np.prod(out[0])) * reduction[name]
    for c in convs.values():
        if "macs" in c:
            c["gmac_per_s"] = c["macs"] / (c["us"] * 1e-6) / 1e9
    macs = sum(c.get("macs", 0) for c in convs.values())
    conv_us = sum(c["us"] for c in convs.values())
    return {"us_per_run": sum(by_op.values()), "by_op_us": dict(sorted(by_op.items(), key=lambda kv: -kv[1])),
            "conv_macs": macs, "conv_gmac_per_s": macs / (conv_us * 1e-6) / 1e9 if conv_us else None,
            "convolutions": dict(sorted(convs.items(), key=lambda kv: -kv[1]["us"]))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=3, help="Rounds of the three flights (medians).")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ort-profile", action="store_true", help="Also onnxruntime's per-operator profile, hot.")
    a = ap.parse_args()
    if a.rounds < 1:
        raise SystemExit(f"--rounds {a.rounds} must be at least 1")

    import numpy as np

    from aerotact.app.bench import Fixtures
    from aerotact.app.bench.stages import _fly_push_once
    from aerotact.perception.texture import runtime as rt

    fx = Fixtures(progress=lambda m: sys.stderr.write(f"[cnn_flight] {m}\n"))
    model_cls, recognizer_cls = rt.OnnxTextureModel, rt.TextureRecognizer
    run, prep, update = model_cls.predict_input, model_cls.preprocess, recognizer_cls.update
    pc = time.perf_counter
    clocks = {"network": [], "input": [], "recogniser": []}
    mode = {"kind": "network", "wait_s": 0.0, "replay": [], "keep": None}

    def timed_run(self, x, batch_size=64):
        t0 = pc()
        if mode["kind"] == "stand_in":
            out = mode["replay"][len(clocks["network"])]
            while pc() - t0 < mode["wait_s"]:
                pass
        else:
            out = run(self, x, batch_size)
            if mode["keep"] is not None:
                mode["keep"].append((x.copy(), out.copy()))
        clocks["network"].append(pc() - t0)
        return out

    def timed(fn, key):
        def w(*args, **kwargs):
            t0 = pc()
            try:
                return fn(*args, **kwargs)
            finally:
                clocks[key].append(pc() - t0)
        return w

    try:
        path = str(fx.texture_models((120, 160))["onnx_int8"])
        model_cls.predict_input, model_cls.preprocess = timed_run, timed(prep, "input")
        recognizer_cls.update = timed(update, "recogniser")

        def flight(kind: str):
            for v in clocks.values():
                v.clear()
            mode["kind"] = kind
            res, sim_s = _fly_push_once(fx, seed=a.seed, texture_model="" if kind == "plain" else path)
            wall = res.wall_s
            row = {"wall_s": wall, "rtf": sim_s / wall, "frames": len(clocks["network"]),
                   **{f"{k}_s": sum(v) for k, v in clocks.items()}}
            row["rest_s"] = wall - row["recogniser_s"]
            return row, res, sim_s

        sys.stderr.write("[cnn_flight] warm-up flights\n")
        flight("plain")
        mode["keep"] = []
        _, ref_res, sim_s = flight("network")  # its inputs and likelihoods, in order
        kept, mode["keep"] = mode["keep"], None
        mode["replay"] = [o for _, o in kept]
        rows: dict[str, list] = {"plain": [], "network": [], "stand_in": []}
        same = True
        for r in range(a.rounds):
            for kind in ("plain", "network", "stand_in"):
                sys.stderr.write(f"[cnn_flight] round {r + 1}/{a.rounds}: {kind}\n")
                row, res, _ = flight(kind)
                if kind == "network":
                    mode["wait_s"] = statistics.median(clocks["network"])
                if kind == "stand_in":
                    same = same and np.array_equal(res.data["p"], ref_res.data["p"]) and all(
                        np.array_equal(res.frames[k], ref_res.frames[k]) for k in ("probs", "belief", "label"))
                rows[kind].append(row)
        out = {"seed": a.seed, "sim_s": sim_s, "rounds": a.rounds, "texture_model": "int8 120x160, untrained",
               "stand_in_same_flight": bool(same)}
        for kind, rs in rows.items():
            out[kind] = {k: statistics.median(r[k] for r in rs) for k in rs[0]}
            out[kind]["walls_s"] = [r["wall_s"] for r in rs]
        for kind in ("network", "stand_in"):
            # per round against that round's plain flight (the host drifts between rounds)
            ratios = [r["rest_s"] / p["wall_s"] for r, p in zip(rows[kind], rows["plain"])]
            out[kind]["rest_over_plain"] = statistics.median(ratios)
            out[kind]["rest_over_plain_rounds"] = ratios
            out[kind]["network_ms_per_frame"] = 1e3 * out[kind]["network_s"] / max(out[kind]["frames"], 1)
        inputs = [x for x, _ in kept]
        model = rt.OnnxTextureModel(path, num_threads=1)
        for x in inputs[:20]:
            run(model, x)
        reps = []
        for _ in range(3):
            t0 = pc()
            for x in inputs:
                run(model, x)
            reps.append((pc() - t0) / len(inputs))
        out["network_hot_ms_per_frame"] = 1e3 * statistics.median(reps)
        if a.ort_profile:
            out["ort_profile"] = _ort_profile(path, inputs[:: max(1, len(inputs) // 100)], 3)
        print(json.dumps(out, indent=1))
    finally:
        model_cls.predict_input, model_cls.preprocess, recognizer_cls.update = run, prep, update
        fx.close()


if __name__ == "__main__":
    main()
