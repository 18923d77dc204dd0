"""The files the bad-input catalogue hands the CLI: a few good ones (a small force dataset and
model, a texture dataset, a recording with labels, a flight log) and many bad ones (missing,
empty, garbage, the wrong kind, truncated, malformed), built once into a folder.

``build_kit(root)`` returns ``{name: path}``; the catalogue's arguments name them as
``{name}`` (``cases.py``).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

GARBAGE = bytes(range(256)) * 8


def _png(path: Path, img: np.ndarray) -> None:
    import cv2

    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img[..., ::-1] if img.ndim == 3 else img)


def _labels(path: Path, rows: list[dict], fields=("frame", "t_s", "fx_n", "fy_n", "fz_n")) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(fields), extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return path


def _recording(root: Path) -> dict[str, Path]:
    """A folder of 5 simulated GelSight frames (the first untouched) and its labels."""
    from aerotact.sensors.gelsight import GelContact, GelSightModel

    m = GelSightModel(seed=4)
    rng = np.random.default_rng(0)
    frames = [m.reference_frame(rng)]
    for k in range(1, 5):
        img, _ = m.frame(GelContact(normal_force_n=2.0 * k, shear_force_n=(0.3 * k, 0.0)), rng)
        frames.append(img)
    src = root / "frames"
    for i, im in enumerate(frames):
        _png(src / f"f{i:03d}.png", im)
    rows = [{"frame": f"f{i:03d}.png", "t_s": i / 30, "fx_n": 0.3 * i, "fy_n": 0.0, "fz_n": -2.0 * i}
            for i in range(5)]
    k = {"frames": src, "labels": _labels(root / "labels.csv", rows), "ref": src / "f000.png"}
    d = root / "labels"
    d.mkdir()
    k["labels_dup"] = _labels(d / "dup.csv", rows + [rows[2]])
    k["labels_nan"] = _labels(d / "nan.csv", [*rows[:2], {**rows[2], "fz_n": "nan"}])
    k["labels_inf"] = _labels(d / "inf.csv", [*rows[:2], {**rows[2], "fx_n": "-inf"}])
    k["labels_text"] = _labels(d / "text.csv", [*rows[:2], {**rows[2], "fy_n": "two"}])
    k["labels_cols"] = _labels(d / "cols.csv", rows, fields=("frame", "t_s", "fx_n"))
    k["labels_header"] = _labels(d / "header.csv", [])
    (d / "ragged.csv").write_text("frame,t_s,fx_n,fy_n,fz_n\nf001.png,0.03,0.3\nf002.png,0.07,0.6,0,-4\n")
    k["labels_ragged"] = d / "ragged.csv"
    (d / "extra.csv").write_text("frame,t_s,fx_n,fy_n,fz_n\nf001.png,0.03,0.3,0,-2,99,98\n")
    k["labels_extra"] = d / "extra.csv"
    k["labels_tex"] = _labels(d / "tex.csv", [{**r, "texture": "brick"} for r in rows],
                              fields=("frame", "t_s", "fx_n", "fy_n", "fz_n", "texture"))
    k["labels_nomatch"] = _labels(d / "nomatch.csv", [{**r, "frame": f"x{i}.png"} for i, r in enumerate(rows)])
    k["labels_partial"] = _labels(d / "partial.csv", rows + [{**rows[1], "frame": "f099.png"}])
    k["labels_empty"] = d / "empty.csv"
    k["labels_empty"].write_text("")
    k["labels_binary"] = d / "binary.csv"
    k["labels_binary"].write_bytes(GARBAGE)
    k["labels_backwards"] = _labels(d / "backwards.csv", [{**r, "t_s": 1.0 - r["t_s"]} for r in rows])
    k["labels_blankframe"] = _labels(d / "blank.csv", [*rows[:2], {**rows[2], "frame": ""}])
    # frame folders that are wrong
    one = root / "frames_one"
    _png(one / "f000.png", frames[0])
    k["frames_one"] = one
    mixed = root / "frames_mixed"
    _png(mixed / "f000.png", frames[0])
    _png(mixed / "f001.png", frames[1][:200, :300])
    k["frames_mixed"] = mixed
    corrupt = root / "frames_corrupt"
    _png(corrupt / "f000.png", frames[0])
    (corrupt / "f001.png").write_bytes(GARBAGE)
    k["frames_corrupt"] = corrupt
    tiny = root / "frames_tiny"
    _png(tiny / "f000.png", frames[0][:8, :8])
    _png(tiny / "f001.png", frames[1][:8, :8])
    k["frames_tiny"] = tiny
    blank = root / "frames_blank"
    _png(blank / "f000.png", np.full((240, 320, 3), 128, np.uint8))
    _png(blank / "f001.png", np.full((240, 320, 3), 128, np.uint8))
    k["frames_blank"] = blank
    k["ref_small"] = root / "ref_small.png"
    _png(k["ref_small"], frames[0][:120, :160])
    k["video_garbage"] = root / "garbage.avi"
    k["video_garbage"].write_bytes(GARBAGE)
    k["video_empty"] = root / "empty.avi"
    k["video_empty"].write_bytes(b"")
    return k


def _image_folders(root: Path) -> dict[str, Path]:
    """ImageFolder trees for the texture verbs, each wrong in one way."""
    from aerotact.types import TEXTURE_CLASSES

    rng = np.random.default_rng(1)

    def tree(name, per_class=7, classes=TEXTURE_CLASSES, shape=(32, 40), gray=None, odd=None, corrupt=None):
        base = root / name
        for c in classes:
            for i in range(per_class):
                img = rng.integers(0, 255, (*shape, 3), dtype=np.uint8)
                if c == odd and i == 0:
                    img = img[:, :-4]
                if c == gray and i == 0:
                    img = img[..., 0]
                _png(base / c / f"{i}.png", img)
            if c == corrupt:
                (base / c / "bad.png").write_bytes(GARBAGE)
        return base

    return {
        "imgs_unknown_class": tree("imgs_unknown", classes=(*TEXTURE_CLASSES, "brick")),
        "imgs_empty_class": tree("imgs_emptycls", classes=TEXTURE_CLASSES[:-1]) ,
        "imgs_mixed": tree("imgs_mixed", odd="flat"),
        "imgs_gray": tree("imgs_gray", gray="flat"),
        "imgs_corrupt": tree("imgs_corrupt", corrupt="flat"),
        "imgs_one_per_class": tree("imgs_one", per_class=1),
        "imgs_tiny": tree("imgs_tiny", shape=(4, 4)),
    }


def _logs(root: Path) -> dict[str, Path]:
    """A flight log (the logs tests' synthetic one) and broken copies of it."""
    from aerotact.logs import FlightLog
    from tests.logs.conftest import FRAMES, N, expected

    good = root / "flight.mcap"
    with FlightLog(good, frames=FRAMES) as log:  # flushed often: a cut file keeps its first chunks
        for k in range(N):
            e = expected(k)
            log.vehicle(e["t"], e["p"], e["R"], e["p_ref"], np.eye(3))
            log.forces(e["t"], ft=(e["F_ft"], e["ft"]), tactile=e["tac"], fused=(e["F_ft"], e["fused"]),
                       truth=e["true"], used=e["fused"])
            log.mode(e["t"], e["phase"], 1.0 if e["phase"] == "FORCE" else 0.0, e["phase"] == "FORCE")
            if k % 20 == 19:
                log.flush()
    raw = good.read_bytes()
    mid = len(raw) // 2
    k = {"log": good}
    d = root / "logs"
    d.mkdir()
    for name, data in (("log_half", raw[: len(raw) // 2]), ("log_head", raw[:100]), ("log_magic", raw[:8]),
                       ("log_garbage", GARBAGE), ("log_text", b"not a flight log\n" * 10),
                       ("log_empty", b""), ("log_tail", raw[len(raw) // 2:]),
                       ("log_flipped_early", raw[:200] + bytes(b ^ 0xFF for b in raw[200:2200]) + raw[2200:]),
                       ("log_flipped", raw[:mid] + bytes(b ^ 0xFF for b in raw[mid:mid + 2000]) + raw[mid + 2000:])):
        k[name] = d / f"{name}.mcap"
        k[name].write_bytes(data)
    k["log_dir"] = d / "folder.mcap"
    k["log_dir"].mkdir()
    return k


def _models(root: Path) -> dict[str, Path]:
    """A small force dataset and its kNN model (library calls: no CLI under test here)."""
    from aerotact.datasets.force import generate_dataset, save_dataset
    from aerotact.perception.evaluate import train_force_model

    h5 = root / "force.h5"
    save_dataset(generate_dataset(60, 15, seed=2), h5)
    model = root / "knn.force"
    train_force_model(__import__("aerotact.datasets.force", fromlist=["load_dataset"]).load_dataset(h5), "knn",
                      model, str(h5))
    return {"force_h5": h5, "model": model}


def _texture(root: Path) -> dict[str, Path]:
    from aerotact.datasets.texture import TextureGenConfig, generate_dataset, save_dataset

    h5 = root / "texture.h5"
    ds = generate_dataset(2, 0, 2, 2, config=TextureGenConfig(sensor_seeds=(0,), n_panels=1))
    save_dataset(ds, h5)
    return {"texture_h5": h5, **_texture_models(root)}


def _texture_models(root: Path) -> dict[str, Path]:
    """Untrained texture models of both input modes (the refusals do not need trained weights)
    and frames for ``classify``: 3 good ones, a reference of another size, a grey one."""
    import cv2
    import numpy as np

    from aerotact.perception.texture import TextureClassifier, build_resnet18

    k = {"tex_model_pt": root / "tex_ref.pt", "tex_raw_pt": root / "tex_raw.pt", "frames3": root / "frames3",
         "ref_small_png": root / "ref_100x100.png", "ref_grey_png": root / "ref_grey.png"}
    TextureClassifier(build_resnet18(), input_size=(32, 40)).save(k["tex_model_pt"])
    TextureClassifier(build_resnet18(), input_size=(32, 40), input_mode="raw").save(k["tex_raw_pt"])
    k["frames3"].mkdir()
    rng = np.random.default_rng(0)
    for i in range(3):
        cv2.imwrite(str(k["frames3"] / f"{i}.png"), rng.integers(0, 255, (240, 320, 3), np.uint8))
    cv2.imwrite(str(k["ref_small_png"]), np.zeros((100, 100, 3), np.uint8))
    cv2.imwrite(str(k["ref_grey_png"]), np.zeros((240, 320), np.uint8))
    return k


def _plain(root: Path) -> dict[str, Path]:
    k = {"missing": root / "does_not_exist.yaml", "dir": root / "a_folder", "empty": root / "empty.bin",
         "garbage": root / "garbage.bin", "text": root / "notes.txt", "emptydir": root / "empty_folder"}
    k["dir"].mkdir()
    (k["dir"] / "x.txt").write_text("x")
    k["emptydir"].mkdir()
    k["empty"].write_bytes(b"")
    k["garbage"].write_bytes(GARBAGE)
    k["text"].write_text("hello\n")
    for name in ("missing_model.force", "missing.onnx", "missing.h5", "missing.mcap", "missing_frames",
                 "missing.csv", "missing.png", "missing.pt"):
        k[name.replace(".", "_")] = root / name
    k["garbage_onnx"] = root / "garbage.onnx"
    k["garbage_onnx"].write_bytes(GARBAGE)
    k["garbage_pt"] = root / "garbage.pt"
    k["garbage_pt"].write_bytes(GARBAGE)
    k["garbage_force"] = root / "garbage.force"
    k["garbage_force"].write_bytes(GARBAGE)
    k["garbage_h5"] = root / "garbage.h5"
    k["garbage_h5"].write_bytes(GARBAGE)
    k["garbage_png"] = root / "garbage.png"
    k["garbage_png"].write_bytes(GARBAGE)
    return k


def build_kit(root: str | Path, texture: bool = True) -> dict[str, Path]:
    """Every file of the catalogue under ``root`` (about 10 s: the force dataset and model)."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    kit: dict[str, Path] = {}
    for part in (_plain, _recording, _image_folders, _logs, _models, *((_texture,) if texture else ())):
        kit.update(part(root))
    return kit
