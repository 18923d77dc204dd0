"""The texture verbs of the CLI: dataset, train and eval texture, and their error exits."""

import json
from pathlib import Path

import typer
from typer.testing import CliRunner

from aerotact.perception.texture import TextureClassifier
from aerotact.types import TEXTURE_CLASSES


def _app():
    from aerotact.cli import texture as ct

    app = typer.Typer()
    ds, tr, ev = typer.Typer(), typer.Typer(), typer.Typer()
    ds.command("texture")(ct.dataset_texture)
    tr.command("texture")(ct.train_texture)
    ev.command("texture")(ct.eval_texture)
    app.add_typer(ds, name="dataset")
    app.add_typer(tr, name="train")
    app.add_typer(ev, name="eval")
    app.command("classify")(ct.classify)
    return app


def test_cli_dataset_train_eval(tmp_path):
    app, runner = _app(), CliRunner()
    data, model, out = tmp_path / "t.h5", tmp_path / "m.pt", tmp_path / "ev"
    r = runner.invoke(app, ["dataset", "texture", "--per-class", "3", "--val-per-class", "2", "--test-per-class", "2",
                            "--sensor-seeds", "0", "--panels", "1", "--seed", "3", "--out", str(data), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["frames"] == 7 * 7 and d["per_class"] == {"train": 3, "val": 2, "test": 2}
    r = runner.invoke(app, ["train", "texture", "--data", str(data), "--out", str(model), "--epochs", "1",
                            "--input-size", "32x40", "--batch-size", "8", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert model.is_file() and model.with_suffix(".onnx").is_file() and d["input_size"] == [32, 40]
    r = runner.invoke(app, ["eval", "texture", "--model", str(model), "--data", str(data), "--json",
                            "--repeat", "3", "--out", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    for k in ("accuracy", "per_class_accuracy", "classes", "confusion_matrix", "ms_per_frame_median"):
        assert k in d
    assert d["classes"] == list(TEXTURE_CLASSES) and (out / "confusion_matrix.png").is_file()
    _classify_three_frames(app, runner, model, tmp_path)
    # bad input: exit 2 and "error: ..."
    other = tmp_path / "other.pt"
    r = runner.invoke(app, ["train", "texture", "--data", str(data), "--out", str(other), "--input-size", "7x7"])
    assert r.exit_code == 2 and "error:" in r.output and "input size" in r.output
    r = runner.invoke(app, ["eval", "texture", "--model", str(model), "--data", str(tmp_path / "nope.h5")])
    assert r.exit_code == 2 and "does not exist" in r.output
    r = runner.invoke(app, ["dataset", "texture", "--per-class", "0", "--out", str(data)])
    assert r.exit_code == 2 and "--per-class" in r.output
    empty = tmp_path / "empty"
    empty.mkdir()
    r = runner.invoke(app, ["train", "texture", "--data", str(empty), "--out", str(other)])
    assert r.exit_code == 2 and "no class folders" in r.output


def _classify_three_frames(app, runner, model, tmp_path):
    """classify --json on a folder of 3 frames: the first is the reference (p(none) of a zero
    input, the same whatever the frame), --ref gives another, --out writes the video."""
    import cv2
    import numpy as np

    from aerotact.perception.texture import TextureClassifier

    folder, vid = tmp_path / "three", tmp_path / "vid"
    folder.mkdir()
    rng = np.random.default_rng(1)
    ref = np.full((240, 320, 3), 120, np.uint8)
    frames = [ref, ref.copy(), np.clip(ref + rng.normal(0, 40, ref.shape), 0, 255).astype(np.uint8)]
    for i, f in enumerate(frames):
        cv2.imwrite(str(folder / f"f{i}.png"), f)
    r = runner.invoke(app, ["classify", str(folder), "--model", str(model), "--json", "--out", str(vid)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["frames"] == 3 and d["classes"] == list(TEXTURE_CLASSES) and d["ms_per_frame_median"] > 0
    assert [p["index"] for p in d["per_frame"]] == [0, 1, 2]
    clf = TextureClassifier.load(model)
    p_zero = clf.predict_proba(ref, reference=ref)[0, 0]
    # frames 0 and 1 equal the reference: zero input, the same p(none)
    assert abs(d["per_frame"][0]["p_none"] - p_zero) < 1e-4 and abs(d["per_frame"][1]["p_none"] - p_zero) < 1e-4
    assert all(len(p["belief"]) == len(TEXTURE_CLASSES) and abs(sum(p["belief"]) - 1) < 1e-6 for p in d["per_frame"])
    video = Path(d["video"])
    assert video.is_file() and video.stat().st_size > 0
    cap = cv2.VideoCapture(str(video))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 3
    # --ref: the noisy frame as the reference, so frame 2 gives the zero input
    cv2.imwrite(str(tmp_path / "ref.png"), frames[2])
    r = runner.invoke(app, ["classify", str(folder), "--model", str(model), "--ref", str(tmp_path / "ref.png"),
                            "--json"])
    assert r.exit_code == 0, r.output
    assert abs(json.loads(r.stdout)["per_frame"][2]["p_none"] - p_zero) < 1e-4
    r = runner.invoke(app, ["classify", str(folder), "--model", str(model), "--json", "--out", str(vid)])
    assert r.exit_code == 2 and "--force" in r.output


def test_cli_indenter_presses_through_dataset_train_and_eval(tmp_path):
    app, runner = _app(), CliRunner()
    data, model = tmp_path / "t.h5", tmp_path / "m.pt"
    r = runner.invoke(app, ["dataset", "texture", "--per-class", "2", "--val-per-class", "2", "--test-per-class", "2",
                            "--sensor-seeds", "0", "--panels", "1", "--indenters", "1.5", "--out", str(data),
                            "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["indenters"] == {"train": 3, "val": 3, "test": 3} and d["frames"] == 3 * (7 * 2 + 3)
    r = runner.invoke(app, ["train", "texture", "--data", str(data), "--out", str(model), "--epochs", "1",
                            "--input-size", "32x40", "--batch-size", "8", "--no-small-map-gemm", "--json"])
    assert r.exit_code == 0, r.output
    # oneDNN's kernels throughout, as asked, and the model says so
    assert TextureClassifier.load(model).info["train_config"]["small_map_gemm"] is False
    r = runner.invoke(app, ["eval", "texture", "--model", str(model), "--data", str(data), "--repeat", "2", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["n"] == 14 and d["contact_only"]["n"] == 3 and 0 <= d["contact_only"]["as_contact"] <= 3
    r = runner.invoke(app, ["eval", "texture", "--model", str(model), "--data", str(data), "--repeat", "2"])
    assert r.exit_code == 0 and "contact-only (indenter) frames called contact" in r.output
