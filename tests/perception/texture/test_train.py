"""Seeded training: history, checkpoint and resume, bad splits (aerotact.perception.texture.train)."""

import pytest
import torch
from pydantic import ValidationError

import aerotact.perception.texture.train as train_mod
from aerotact.app.demo import _checkpoint_loads
from aerotact.configbase import ConfigError, with_fields
from aerotact.perception.texture.train import (
    TrainConfig,
    _adamw,
    _conv_im2col,
    _small_maps_as_gemm,
    load_checkpoint,
    train_classifier,
)
from tests.perception.texture.synthetic import SyntheticFrames
from tests.planted import RunsOnUnpickle


def test_training_writes_history_and_checkpoint(tiny_model):
    _, hist, d, _ = tiny_model
    assert len(hist["epochs"]) == 1 and 0 <= hist["best_val_acc"] <= 1
    assert (d / "m.ckpt").is_file()


def test_resume_from_checkpoint(tmp_path):
    tr, va = SyntheticFrames(2, 0), SyntheticFrames(1, 1)
    ck = str(tmp_path / "r.ckpt")
    cfg = TrainConfig(input_size=(32, 40), epochs=2, batch_size=7, num_threads=2, checkpoint=ck, time_limit_s=0.0)
    _, h1 = train_classifier(tr, va, cfg)
    assert h1["stopped"] == "time_limit" and len(h1["epochs"]) == 1
    cfg2 = TrainConfig(input_size=(32, 40), epochs=2, batch_size=7, num_threads=2, checkpoint=ck, resume=True,
                       patience=0)
    _, h2 = train_classifier(tr, va, cfg2)
    assert [e["epoch"] for e in h2["epochs"]] == [0, 1] and h2["stopped"] == "epochs"
    bad = TrainConfig(input_size=(48, 64), epochs=2, checkpoint=ck, resume=True)
    with pytest.raises(ValueError, match="checkpoint"):
        train_classifier(tr, va, bad)


class _Stop(Exception):
    pass


def test_resumed_training_gives_the_weights_of_an_uninterrupted_one(tmp_path):
    tr, va = SyntheticFrames(2, 0), SyntheticFrames(1, 1)
    kw = {"input_size": (32, 40), "epochs": 2, "batch_size": 7, "num_threads": 2, "patience": 0}
    whole, h = train_classifier(tr, va, TrainConfig(**kw))
    ck = str(tmp_path / "r.ckpt")
    seen = []

    def stop_in_epoch_2(n):  # the first batch of epoch 2: epoch 1's checkpoint is on disk
        seen.append(n)
        if sum(seen) > len(tr):
            raise _Stop

    with pytest.raises(_Stop):
        train_classifier(tr, va, TrainConfig(**kw, checkpoint=ck), progress=stop_in_epoch_2)
    assert load_checkpoint(ck)["epoch"] == 0
    resumed, h2 = train_classifier(tr, va, TrainConfig(**kw, checkpoint=ck, resume=True))
    a, b = whole.model.state_dict(), resumed.model.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert [e["val_acc"] for e in h2["epochs"]] == [e["val_acc"] for e in h["epochs"]]


def _adam_steps(opt_of, steps=5):
    """A small network's parameters after ``steps`` AdamW steps on fixed data (optimiser from ``opt_of``)."""
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(6, 16), torch.nn.Tanh(), torch.nn.Linear(16, 3))
    x, y = torch.randn(32, 6), torch.randint(0, 3, (32,))
    opt = opt_of(net.parameters())
    for _ in range(steps):
        opt.zero_grad(set_to_none=True)
        torch.nn.functional.cross_entropy(net(x), y).backward()
        opt.step()
    return opt, torch.cat([q.detach().flatten() for q in net.parameters()])


def test_adamw_is_fused_on_the_cpu_and_makes_the_loops_update_at_rounding_level():
    fused, w_fused = _adam_steps(lambda ps: _adamw(ps, 1e-2, 1e-4))
    loop, w_loop = _adam_steps(lambda ps: torch.optim.AdamW(ps, lr=1e-2, weight_decay=1e-4))
    assert fused.param_groups[0]["fused"] is True and not loop.param_groups[0]["fused"]
    moved = (w_loop - _adam_steps(lambda ps: torch.optim.AdamW(ps, lr=1e-2, weight_decay=1e-4), 0)[1]).abs()
    assert float(moved.min()) > 0  # every weight moved, so the comparison below reads the update
    assert torch.allclose(w_fused, w_loop, rtol=1e-5, atol=1e-6)


def test_adamw_falls_back_to_the_loop_on_a_device_without_the_fused_kernel(monkeypatch):
    real = torch.optim.AdamW

    def no_fused_kernel(params, **kw):  # what PyTorch raises for parameters on such a device
        if kw.get("fused"):
            raise RuntimeError("`fused=True` requires all the params to be floating point Tensors of supported devices")
        return real(params, **kw)

    monkeypatch.setattr(torch.optim, "AdamW", no_fused_kernel)
    opt = _adamw(iter([torch.zeros(3, requires_grad=True)]), 1e-3, 0.0)
    assert not opt.param_groups[0]["fused"] and len(opt.param_groups[0]["params"]) == 1


def test_a_checkpoint_of_the_loop_resumes_with_the_loop(tmp_path, monkeypatch):
    """A checkpoint from before the fused optimiser goes on with the arithmetic it began with."""
    tr, va = SyntheticFrames(2, 0), SyntheticFrames(1, 1)
    ck = tmp_path / "r.ckpt"
    kw = {"input_size": (32, 40), "epochs": 2, "batch_size": 7, "num_threads": 2, "checkpoint": str(ck)}
    train_classifier(tr, va, TrainConfig(**kw, time_limit_s=0.0))
    c = load_checkpoint(ck)
    assert all(g["fused"] is True for g in c["optimizer"]["param_groups"])
    for g in c["optimizer"]["param_groups"]:
        g["fused"] = None  # as torch.optim.AdamW() wrote it
    torch.save(c, ck)
    seen = []
    real = train_mod._resume

    def spy(run, *a, **k):
        real(run, *a, **k)
        seen.append(run.opt.param_groups[0]["fused"])

    monkeypatch.setattr(train_mod, "_resume", spy)
    _, h = train_classifier(tr, va, TrainConfig(**kw, resume=True, patience=0))
    assert seen == [None] and [e["epoch"] for e in h["epochs"]] == [0, 1]


@pytest.mark.parametrize("shape", [(5, 8, 2, 2, 3, 1, 1, False), (5, 8, 3, 4, 3, 2, 1, True),
                                   (4, 6, 2, 3, 3, 1, 1, True), (3, 4, 5, 6, 5, 3, 2, False)])
def test_a_small_map_convolution_as_im2col_gives_the_kernels_output_and_gradients(shape):
    ci, co, h, w, k, stride, pad, bias = shape
    torch.manual_seed(0)
    conv = torch.nn.Conv2d(ci, co, k, stride, pad, bias=bias).train()
    x = torch.randn(6, ci, h, w, requires_grad=True)
    ref = torch.nn.functional.conv2d(x, conv.weight, conv.bias, stride, pad)
    assert ref.shape[2] * ref.shape[3] <= train_mod._GEMM_MAX_PIXELS
    g = torch.randn_like(ref)
    want = torch.autograd.grad(ref, [x, *conv.parameters()], g)
    out = _conv_im2col(conv, x)
    got = torch.autograd.grad(out, [x, *conv.parameters()], g)
    assert out.shape == ref.shape and torch.allclose(out, ref, atol=1e-5)
    assert not torch.equal(out, ref) or k * k * ci < 4  # another summation order: the path was taken
    for a, b in zip(got, want):
        assert a.shape == b.shape and torch.allclose(a, b, atol=1e-5)


def test_im2col_is_only_for_small_maps_in_training_on_the_cpu():
    torch.manual_seed(0)
    conv = torch.nn.Conv2d(8, 8, 3, 1, 1, bias=False)
    big, small = torch.randn(2, 8, 3, 3), torch.randn(2, 8, 2, 3)  # 9 and 6 output pixels
    kernel = torch.nn.Conv2d.forward
    assert torch.equal(_conv_im2col(conv.train(), big), kernel(conv, big))
    assert torch.equal(_conv_im2col(conv.eval(), small), kernel(conv, small))
    assert not torch.equal(_conv_im2col(conv.train(), small), kernel(conv, small))


def test_small_maps_as_gemm_patches_the_plain_convolutions_only_while_inside():
    from aerotact.perception.texture import build_resnet18

    net = build_resnet18()
    before = {k: v.clone() for k, v in net.state_dict().items()}
    plain = [m for m in net.modules() if isinstance(m, torch.nn.Conv2d) and m.kernel_size != (1, 1)]
    with _small_maps_as_gemm(net, False) as n:
        assert n == 0 and all("forward" not in m.__dict__ for m in plain)
    with pytest.raises(_Stop), _small_maps_as_gemm(net, True) as n:
        assert n == len(plain) == 17 and all("forward" in m.__dict__ for m in plain)
        ref = build_resnet18()
        ref.load_state_dict(before)
        x = torch.randn(2, 3, 48, 64)
        assert torch.equal(net.eval()(x), ref.eval()(x))  # evaluation keeps the kernels, bit for bit
        raise _Stop
    assert all("forward" not in m.__dict__ for m in net.modules())
    after = net.state_dict()
    assert after.keys() == before.keys() and all(torch.equal(after[k], before[k]) for k in after)


def test_training_takes_the_im2col_path_on_small_maps_unless_asked_not_to(monkeypatch):
    calls = []
    real = train_mod._conv_im2col

    def spy(conv, x):
        calls.append((conv.training, tuple(x.shape[2:])))
        return real(conv, x)

    monkeypatch.setattr(train_mod, "_conv_im2col", spy)
    tr, va = SyntheticFrames(1, 0), SyntheticFrames(1, 1)
    kw = {"input_size": (32, 40), "epochs": 1, "batch_size": 7, "num_threads": 2}
    a, _ = train_classifier(tr, va, TrainConfig(**kw))
    assert any(t for t, _ in calls) and any(not t for t, _ in calls)  # the steps and the validation both pass
    assert a.info["train_config"]["small_map_gemm"] is True
    calls.clear()
    b, _ = train_classifier(tr, va, TrainConfig(**kw, small_map_gemm=False))
    assert calls == []
    wa, wb = a.model.state_dict(), b.model.state_dict()
    assert any(not torch.equal(wa[k], wb[k]) for k in wa)  # the same run at rounding level, not bit for bit
    assert all(torch.allclose(wa[k].float(), wb[k].float(), atol=1e-3) for k in wa)


def test_the_checkpoint_is_written_after_the_first_and_last_epoch_and_when_its_interval_has_passed(tmp_path,
                                                                                                     monkeypatch):
    written = []
    save = train_mod._save_checkpoint
    monkeypatch.setattr(train_mod, "_save_checkpoint", lambda run, ck, epoch, *a: (written.append(epoch),
                                                                                     save(run, ck, epoch, *a)))
    tr, va = SyntheticFrames(2, 0), SyntheticFrames(1, 1)
    kw = {"input_size": (32, 40), "epochs": 4, "batch_size": 7, "num_threads": 2, "patience": 0,
          "checkpoint": str(tmp_path / "r.ckpt")}
    train_classifier(tr, va, TrainConfig(**kw, checkpoint_every_s=1e9))
    assert written == [0, 3] and load_checkpoint(tmp_path / "r.ckpt")["epoch"] == 3
    written.clear()
    train_classifier(tr, va, TrainConfig(**kw, checkpoint_every_s=0))
    assert written == [0, 1, 2, 3]


def test_planted_checkpoint_is_refused_and_never_run(tmp_path):
    marker = tmp_path / "pwned"
    ck = tmp_path / "evil.ckpt"
    torch.save({"format": "aerotact.texture-checkpoint/1", "epoch": 0, "payload": RunsOnUnpickle(marker)}, ck)
    tr, va = SyntheticFrames(1, 0), SyntheticFrames(1, 1)
    cfg = TrainConfig(input_size=(32, 40), epochs=1, batch_size=7, num_threads=2, checkpoint=str(ck), resume=True)
    with pytest.raises(ValueError, match="weights_only=True.*not used") as e:
        train_classifier(tr, va, cfg)
    assert str(ck) in str(e.value) and not marker.exists()
    assert not _checkpoint_loads(ck) and not ck.exists() and not marker.exists()  # the demo deletes it
    torch.save({"format": "something/else"}, ck)
    with pytest.raises(ValueError, match="checkpoint format 'something/else'"):
        load_checkpoint(ck)
    ck.write_bytes(b"PK\x03\x04 cut short")
    with pytest.raises(ValueError, match="not used"):
        load_checkpoint(ck)


def test_training_rejects_bad_splits():
    tr, va = SyntheticFrames(1, 0), SyntheticFrames(1, 1)
    tr.labels = tr.labels.copy()
    tr.labels[tr.labels == 4] = 3
    with pytest.raises(ValueError, match="quartz_stone"):
        train_classifier(tr, va, TrainConfig(input_size=(32, 40), epochs=1))
    empty = SyntheticFrames(0, 0)
    with pytest.raises(ValueError, match="empty"):
        train_classifier(empty, va, TrainConfig(input_size=(32, 40), epochs=1))


def test_config_is_frozen_validated_and_copied_with_checks():
    cfg = TrainConfig(input_size="64x80", epochs=2)
    assert cfg.input_size == (64, 80)
    with pytest.raises(ValidationError):
        cfg.epochs = 3
    for bad, field in ((dict(input_size="7x7"), "input size"), (dict(epochs=0), "epochs"),
                       (dict(batch_size=1), "batch_size"), (dict(lr=0.0), "lr"), (dict(device="gpu"), "device"),
                       (dict(num_threads=0), "num_threads"), (dict(time_limit_s=-1.0), "time_limit_s"),
                       (dict(epoch=3), "epoch")):
        with pytest.raises(ValueError, match=field):
            TrainConfig(**bad)
    resumed = with_fields(cfg, checkpoint="m.ckpt", resume=True)
    assert resumed.resume and resumed.checkpoint == "m.ckpt" and resumed.input_size == (64, 80)
    with pytest.raises(ConfigError, match="TrainConfig.batch_size"):
        with_fields(cfg, batch_size=1)
    assert cfg.model_dump(mode="json")["input_size"] == [64, 80]


def test_early_stopping_counts_only_epochs_past_the_one_cycle_peak(tiny_model):
    from aerotact.perception.texture.train import _stale_epochs

    def hist(lrs, best):
        return {"best_epoch": best, "epochs": [{"epoch": i, "lr_end": lr} for i, lr in enumerate(lrs)]}

    peak = 1e-3
    # epochs 1-3 without gain, the rate still near its peak at the end of 1 and 2: only 3 counts
    assert _stale_epochs(hist([4e-4, 9e-4, 7e-4, 3e-4], 0), peak) == 1
    assert _stale_epochs(hist([4e-4, 9e-4, 4e-4, 1e-4], 1), peak) == 2
    assert _stale_epochs({"best_epoch": -1, "epochs": []}, peak) == 0
    # records of before lr_end was kept count as they did
    assert _stale_epochs({"best_epoch": 0, "epochs": [{"epoch": 0}, {"epoch": 1}, {"epoch": 2}]}, peak) == 2
    _, h, _, _ = tiny_model
    assert all(0 < e["lr_end"] < 2e-3 for e in h["epochs"])


def test_precision_resolves_auto_to_the_native_arithmetic_and_refuses_others(monkeypatch):
    from aerotact.perception.texture.train import resolve_precision

    assert resolve_precision("fp32", "cpu") == "fp32" and resolve_precision("bf16", "cpu") == "bf16"
    for avx512_bf16, amx, want in ((True, False, "bf16"), (False, True, "bf16"), (False, False, "fp32")):
        monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda v=avx512_bf16: v, raising=False)
        monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda v=amx: v, raising=False)
        assert resolve_precision("auto", "cpu") == want
    with pytest.raises(ValueError, match="precision 'fp16'.*'fp32', 'bf16', 'auto'"):
        resolve_precision("fp16", "cpu")
    with pytest.raises(ValidationError):
        TrainConfig(precision="half")


def test_bf16_training_runs_autocast_and_keeps_a_float32_model():
    tr, va = SyntheticFrames(2, 0), SyntheticFrames(1, 1)
    kw = {"input_size": (32, 40), "epochs": 1, "batch_size": 7, "num_threads": 2, "patience": 0}
    fp32, h32 = train_classifier(tr, va, TrainConfig(**kw))
    bf16, h16 = train_classifier(tr, va, TrainConfig(**kw, precision="bf16"))
    assert fp32.info["precision"] == "fp32" and bf16.info["precision"] == "bf16"
    a, b = fp32.model.state_dict(), bf16.model.state_dict()
    assert all(b[k].dtype == a[k].dtype for k in a)  # float32 weights, int64 batch-norm counters
    assert all(v.dtype == torch.float32 for v in b.values() if v.is_floating_point())
    # the same batches, other arithmetic: the weights differ, not by much
    w = "conv1.weight"
    assert not torch.equal(a[w], b[w]) and float((a[w] - b[w]).abs().max()) < 0.05 * float(a[w].abs().max())
    assert h16["epochs"][0]["train_loss"] == pytest.approx(h32["epochs"][0]["train_loss"], rel=0.1)


def test_a_checkpoint_resumes_only_in_its_own_precision(tmp_path):
    tr, va = SyntheticFrames(2, 0), SyntheticFrames(1, 1)
    ck = str(tmp_path / "p.ckpt")
    kw = {"input_size": (32, 40), "epochs": 2, "batch_size": 7, "num_threads": 2, "checkpoint": ck}
    train_classifier(tr, va, TrainConfig(**kw, time_limit_s=0.0))
    assert load_checkpoint(ck)["precision"] == "fp32"
    with pytest.raises(ValueError, match="trained in fp32; this run trains in bf16"):
        train_classifier(tr, va, TrainConfig(**kw, resume=True, precision="bf16"))
