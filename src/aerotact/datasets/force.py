"""Force-calibration data: the paper's tabletop rig in simulation, real recordings, HDF5 I/O.

**Simulated rig** (paper Sec. IV-B: the GelSight beside an F/T sensor, pressed by hand
against different surfaces). Each sample is one press: a texture from the library, a normal
force ``U(0, 15)`` N, a shear up to the friction limit ``|Q| <= mu F_n`` in a random
direction, a small twist below the gross-slip torque, a random contact location (+-2 mm)
and a small tilt (3 deg std). The press is rendered as the camera sees it while loading
(half-way, then the full load) and the real perception path runs on the images:
``MarkerTracker`` against the sensor's no-contact reference -> the 78-dim feature. The label
is what the rig's F/T sensor reads.

Noise comes only from physical sources: camera noise (in the renderer) and the tracking
jitter it causes; gel hysteresis and creep (the gel's deformation for a given force varies
from press to press: a per-press factor on the normal response, std 3 %, and on the shear
response, std 5 %); the rig's F/T sensor (resolution noise, std 0.01 N, ATI Gamma class) and
its mounting (a fixed in-plane misalignment of the F/T frame to the gel, std 1 deg per rig).

**Real recordings** (``load_recording``): a folder of frames (PNG/JPEG, sorted by name) or
a video, and a CSV with one row per frame; see ``docs/datasets.md`` for the format.

**Storage**: HDF5, layout in ``docs/datasets.md``; the ``format`` attribute
``aerotact.force-dataset/2`` and the ``sha256`` checksums of the root and of each split are
checked on reading.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import Field, field_validator

from aerotact.configbase import BlockConfig
from aerotact.files import atomic_path
from aerotact.perception.markers import MarkerTracker
from aerotact.sensors.gelsight.config import GelSightConfig
from aerotact.sensors.gelsight.contact import GelContact
from aerotact.sensors.gelsight.sensor import GelSightModel
from aerotact.sensors.gelsight.textures import make_texture, sample_patch
from aerotact.types import TEXTURE_CLASSES

__all__ = [
    "DATASET_FORMAT",
    "RigConfig",
    "ForceSplit",
    "ForceDataset",
    "generate_split",
    "generate_dataset",
    "save_dataset",
    "load_dataset",
    "load_recording",
    "read_labels",
    "read_image",
    "read_frames",
]

DATASET_FORMAT = "aerotact.force-dataset/2"
_TILE_MM = 40.0


class RigConfig(BlockConfig):
    """Parameters of the simulated calibration rig (paper Sec. IV-B; see the module docstring)."""

    max_force_n: float = Field(
        15.0, gt=0, description="[N] Normal force range U(0, max) of a press: the range the gel's stiffness is "
        "calibrated over (15 N indents 1.0 mm, sensors/gelsight/config.py) and the supervisor's push limit.")
    max_shear_fraction: float = Field(
        1.0, ge=0, le=1, description="[1] Shear magnitude U(0, f) mu F_n in a random direction: 1 reaches the "
        "friction limit.")
    textures: tuple[str, ...] = Field(
        TEXTURE_CLASSES[1:], min_length=1, description="Surfaces pressed (paper: 'different surfaces'; here the "
        "six wall textures of TEXTURE_CLASSES).")
    centre_range_mm: float = Field(
        2.0, ge=0, description="[mm] Contact location U(-r, r) per axis on the gel.")
    tilt_std_deg: float = Field(3.0, ge=0, description="[deg] Surface tilt N(0, std) per axis.")
    normal_hysteresis_std: float = Field(
        0.03, ge=0, description="[1] Relative per-press variation of the gel's normal response (hysteresis and "
        "creep of the elastomer).")
    shear_hysteresis_std: float = Field(
        0.05, ge=0, description="[1] Relative per-press variation of the gel's shear response.")
    ft_noise_n: float = Field(
        0.01, ge=0, description="[N] Std per axis of the rig's F/T sensor noise (ATI Gamma class, the paper's "
        "F/T sensor; its resolution is 1/80 N, sensors/ft.py).")
    mount_yaw_std_deg: float = Field(
        1.0, ge=0, description="[deg] Std of the rig's fixed in-plane misalignment of the F/T frame to the gel "
        "(one draw per rig).")
    n_markers: int = Field(39, ge=1, description="Markers tracked (paper Sec. III-B-1: the central 39, a 78-dim "
                           "feature).")

    @field_validator("textures")
    @classmethod
    def _known_textures(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        bad = [t for t in value if t not in TEXTURE_CLASSES[1:]]
        if bad:
            raise ValueError(f"textures {bad} not allowed; choose from {TEXTURE_CLASSES[1:]}")
        return value


@dataclass
class ForceSplit:
    """One split of a force dataset (all arrays have n rows).

    Attributes
    ----------
    features : (n, 2N) float32     marker feature (dx, dy interleaved) [px]
    forces : (n, 3) float32        label: force on the gel, sensor frame S [N]
    torque_nm : (n,) float32       twist about z_S [N m]
    texture_id : (n,) int8         index in TEXTURE_CLASSES
    valid : (n,) bool              tracking reported the frame valid
    true_disp : (n, 2N) float32    true marker displacement (simulation only; NaN for real data)
    t_s : (n,) float64             capture time (real recordings; NaN for the rig)
    seed : int
    """

    features: np.ndarray
    forces: np.ndarray
    torque_nm: np.ndarray
    texture_id: np.ndarray
    valid: np.ndarray
    true_disp: np.ndarray
    t_s: np.ndarray
    seed: int = -1

    def __len__(self) -> int:
        return int(self.features.shape[0])

    def subset(self, rows: slice | np.ndarray) -> ForceSplit:
        """The same split restricted to ``rows`` (a slice or an index/boolean array)."""
        return ForceSplit(**{k: getattr(self, k)[rows] for k in _SPLIT_FIELDS}, seed=self.seed)


@dataclass
class ForceDataset:
    """Train and test splits with the sensor they came from.

    Attributes
    ----------
    train, test : ForceSplit
    reference_px : (N, 2) ndarray    reference positions of the tracked markers [px]
    sensor_config : dict             GelSightConfig (or a description of a real sensor)
    meta : dict                      generator parameters, seeds, package version, source
    """

    train: ForceSplit
    test: ForceSplit
    reference_px: np.ndarray
    sensor_config: dict
    meta: dict = field(default_factory=dict)


def _sample_press(rng: np.random.Generator, rig: RigConfig, gel: GelSightConfig, tiles: dict):
    """Draw one press; return (GelContact at full load, label force, torque, texture id)."""
    tex = rig.textures[int(rng.integers(len(rig.textures)))]
    fn = float(rng.uniform(0.0, rig.max_force_n))
    mu = gel.friction_coefficient
    q = mu * fn * float(rng.uniform(0.0, rig.max_shear_fraction))
    ang = float(rng.uniform(-math.pi, math.pi))
    qx, qy = q * math.cos(ang), q * math.sin(ang)
    # Gross-slip torque of a Hertz contact is (3 pi / 16) mu P a; stay below half of it.
    a_mm = float(gel.contact_radius_m(gel.indentation_m(fn))) * 1e3
    tz = float(rng.uniform(-0.5, 0.5)) * (3 * math.pi / 16) * mu * fn * a_mm * 1e-3
    centre = tuple(float(c) for c in rng.uniform(-rig.centre_range_mm, rig.centre_range_mm, 2))
    tilt = tuple(float(t) for t in np.radians(rng.normal(0.0, rig.tilt_std_deg, 2)))
    tile = tiles[tex]
    patch = sample_patch(
        tile,
        gel.pixel_pitch_mm,
        tuple(float(c) for c in rng.uniform(0, _TILE_MM, 2)),
        float(rng.uniform(-math.pi, math.pi)),
        gel.shape,
        gel.pixel_pitch_mm,
    )
    # Hysteresis / creep: the gel responds to a slightly different effective load.
    kn = max(0.0, 1.0 + rig.normal_hysteresis_std * float(rng.normal()))
    kt = 1.0 + rig.shear_hysteresis_std * float(rng.normal())
    contact = GelContact(
        normal_force_n=min(fn * kn, gel.max_force_n),
        shear_force_n=(qx * kt, qy * kt),
        torque_nm=tz * kt,
        centre_mm=centre,
        texture_mm=patch,
        tilt_rad=tilt,
    )
    label = np.array([qx, qy, -fn])
    return contact, label, tz, TEXTURE_CLASSES.index(tex)


def _half(c: GelContact) -> GelContact:
    return GelContact(
        normal_force_n=0.5 * c.normal_force_n,
        shear_force_n=(0.5 * c.shear_force_n[0], 0.5 * c.shear_force_n[1]),
        torque_nm=0.5 * c.torque_nm,
        centre_mm=c.centre_mm,
        texture_mm=c.texture_mm,
        tilt_rad=c.tilt_rad,
    )


class _Rig:
    """Everything one process needs to simulate presses of one rig (built once per process)."""

    def __init__(self, rig: RigConfig, gel: GelSightConfig, sensor_seed: int):
        self.rig, self.gel = rig, gel
        self.model = GelSightModel(gel, seed=sensor_seed)
        sensor_rng = np.random.default_rng([sensor_seed, 99])
        self.tracker = MarkerTracker(self.model.reference_frame(sensor_rng), n_markers=rig.n_markers)
        self.sel = _selected_truth_index(self.model, self.tracker)
        mount = math.radians(rig.mount_yaw_std_deg) * float(np.random.default_rng([sensor_seed, 7]).normal())
        self.cm, self.sm = math.cos(mount), math.sin(mount)
        self.tiles = {
            t: make_texture(t, np.random.default_rng([sensor_seed, 11, TEXTURE_CLASSES.index(t)]),
                            size_mm=_TILE_MM, pitch_mm=gel.pixel_pitch_mm)
            for t in rig.textures
        }

    def press(self, ss: np.random.SeedSequence):
        """One press -> (feature, valid, label, torque, texture id, true displacement)."""
        rng = np.random.default_rng(ss)
        contact, label, tz, tid = _sample_press(rng, self.rig, self.gel, self.tiles)
        self.tracker.reset()
        img_half, _ = self.model.frame(_half(contact), rng)
        self.tracker.update(img_half)
        img, truth = self.model.frame(contact, rng)
        fld = self.tracker.update(img)
        # The F/T frame is misaligned with the gel by the mount yaw; it adds its own noise.
        fx, fy, fz = label
        label = np.array([self.cm * fx - self.sm * fy, self.sm * fx + self.cm * fy, fz])
        label += rng.normal(0.0, self.rig.ft_noise_n, 3)
        true = truth.marker_displacement_px[self.sel].reshape(-1)
        return fld.feature(), fld.frame_valid, label, tz, tid, true


_RIGS: dict = {}


def _rig(rig: RigConfig, gel: GelSightConfig, sensor_seed: int) -> _Rig:
    key = (repr(rig), gel.model_dump_json(), sensor_seed)
    if key not in _RIGS:
        _RIGS.clear()
        _RIGS[key] = _Rig(rig, gel, sensor_seed)
    return _RIGS[key]


def _chunk(args):
    rig, gel, sensor_seed, seed, lo, hi, n = args
    r = _rig(rig, gel, sensor_seed)
    seqs = np.random.SeedSequence([int(seed), 1]).spawn(n)[lo:hi]
    return lo, [r.press(ss) for ss in seqs]


def generate_split(
    n: int,
    seed: int,
    rig: RigConfig | None = None,
    gel: GelSightConfig | None = None,
    sensor_seed: int = 0,
    progress: Callable[[int], None] | None = None,
    workers: int = 1,
    executor=None,
) -> tuple[ForceSplit, np.ndarray]:
    """Simulate ``n`` rig presses through the real image pipeline.

    Parameters
    ----------
    n : int
        Samples (> 0).
    seed : int
        Seed of the presses (use different seeds for train and test). Sample ``i`` depends only
        on ``seed`` and ``i``, not on ``workers``.
    rig : RigConfig
    gel : GelSightConfig
    sensor_seed : int
        The sensor instance (marker pattern, background): the same for all splits of a rig.
    progress : callable(k)
        Called with the number of samples just finished.
    workers : int
        Processes (each builds its own sensor once, about 1.5 s).
    executor : aerotact.executor.Executor, optional
        Where the chunks of presses run instead (a Ray cluster, a pool the caller keeps);
        the presses are the same on any.

    Returns
    -------
    ForceSplit, and the reference positions (N, 2) of the tracked markers [px].
    """
    _check_sizes(workers, n=n)
    rig = rig or RigConfig()
    gel = gel or GelSightConfig()
    (out,) = _run_splits([(n, seed)], rig, gel, sensor_seed, progress, workers, executor)
    ref = _rig(rig, gel, sensor_seed).tracker.reference_px.copy()
    return out, ref


def _check_sizes(workers, **counts) -> None:
    """``ValueError`` naming the first of ``counts`` (press counts) that is not a positive
    integer, then ``workers``."""
    for name, n in counts.items():
        if not isinstance(n, (int, np.integer)) or n <= 0:
            raise ValueError(f"{name} must be a positive integer, got {n!r}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")


def _run_splits(splits: list[tuple[int, int]], rig: RigConfig, gel: GelSightConfig, sensor_seed: int,
                progress, workers: int, executor) -> list[ForceSplit]:
    """Simulate splits of ``(n, seed)`` presses, their chunks in one pool of ``workers`` (in
    place for one), or on ``executor``; one :class:`ForceSplit` per split."""
    w = executor.workers if executor is not None else workers
    d = 2 * rig.n_markers
    outs = [ForceSplit(
        features=np.zeros((n, d), np.float32),
        forces=np.zeros((n, 3), np.float32),
        torque_nm=np.zeros(n, np.float32),
        texture_id=np.zeros(n, np.int8),
        valid=np.zeros(n, bool),
        true_disp=np.zeros((n, d), np.float32),
        t_s=np.full(n, np.nan),
        seed=int(seed),
    ) for n, seed in splits]
    jobs, where = [], []
    for k, (n, seed) in enumerate(splits):
        step = 50 if w == 1 else max(25, min(250, n // (4 * w) + 1))
        for lo in range(0, n, step):
            jobs.append((rig, gel, sensor_seed, seed, lo, min(n, lo + step), n))
            where.append(k)

    def put(k, lo, rows):
        out = outs[k]
        for j, (feat, ok, label, tz, tid, true) in enumerate(rows):
            i = lo + j
            out.features[i], out.valid[i], out.forces[i] = feat, ok, label
            out.torque_nm[i], out.texture_id[i], out.true_disp[i] = tz, tid, true
        if progress is not None:
            progress(len(rows))

    from aerotact.executor import make_executor

    ex = executor or make_executor("local", workers)  # one worker: in this process
    try:
        for o in ex.map(_chunk, jobs):  # in any order: each chunk says where it goes
            put(where[o.index], *o.value)
    finally:
        if executor is None:
            ex.close()
    return outs


def _selected_truth_index(model: GelSightModel, tracker: MarkerTracker) -> np.ndarray:
    """For each tracked marker, the index of the simulator's marker it is (nearest)."""
    ref = model.markers.reference_px
    d = np.linalg.norm(ref[None, :, :] - tracker.reference_px[:, None, :], axis=2)
    return np.argmin(d, axis=1)


def generate_dataset(
    n_train: int = 10_000,
    n_test: int = 1_300,
    seed: int = 0,
    rig: RigConfig | None = None,
    gel: GelSightConfig | None = None,
    sensor_seed: int = 0,
    progress: Callable[[int], None] | None = None,
    workers: int = 1,
    executor=None,
) -> ForceDataset:
    """Train and test splits with disjoint press seeds (``[seed, 0]`` and ``[seed, 1]``),
    from one simulated sensor (the paper's sizes by default); both splits' chunks run in one
    pool (each worker builds the sensor once), the presses those :func:`generate_split` gives."""
    from aerotact import __version__

    rig = rig or RigConfig()
    gel = gel or GelSightConfig()
    _check_sizes(workers, n_train=n_train, n_test=n_test)
    train, test = _run_splits([(n_train, seed * 2), (n_test, seed * 2 + 1)], rig, gel, sensor_seed, progress,
                              workers, executor)
    ref = _rig(rig, gel, sensor_seed).tracker.reference_px.copy()
    meta = {
        "source": "simulated tabletop rig",
        "rig": rig.model_dump(mode="json"),
        "seed": seed,
        "train_seed": train.seed,
        "test_seed": test.seed,
        "sensor_seed": sensor_seed,
        "package_version": __version__,
    }
    return ForceDataset(train, test, ref, gel.model_dump(mode="json"), meta)


_SPLIT_FIELDS = ("features", "forces", "torque_nm", "texture_id", "valid", "true_disp", "t_s")


def save_dataset(ds: ForceDataset, path: str | Path) -> None:
    """Write an HDF5 file (layout in docs/datasets.md) with its checksums, under a temporary name
    moved into place when complete."""
    import h5py

    from aerotact.datasets.storage import seal

    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = DATASET_FORMAT
        f.attrs["sensor_config"] = json.dumps(ds.sensor_config)
        f.attrs["meta"] = json.dumps(ds.meta)
        f.attrs["n_markers"] = int(ds.reference_px.shape[0])
        f.create_dataset("reference_px", data=ds.reference_px)
        seal(f, [("reference_px", np.asarray(ds.reference_px))])
        for name in ("train", "test"):
            sp: ForceSplit = getattr(ds, name)
            g = f.create_group(name)
            g.attrs["seed"] = sp.seed
            for k in _SPLIT_FIELDS:
                g.create_dataset(k, data=getattr(sp, k), compression="gzip", compression_opts=4)
            seal(g, [(k, np.asarray(getattr(sp, k))) for k in _SPLIT_FIELDS])


def load_dataset(path: str | Path) -> ForceDataset:
    """Read a dataset written by ``save_dataset``; check its format version and checksums."""
    from aerotact.datasets.storage import open_versioned, verify

    with open_versioned(path, DATASET_FORMAT, "force dataset", "aerotact dataset force") as f:
        splits = {}
        for name in ("train", "test"):
            g = f[name]
            arrays = {k: g[k][()] for k in _SPLIT_FIELDS}
            verify(g, arrays.items(), path, f"the {name} split")
            splits[name] = ForceSplit(**arrays, seed=int(g.attrs["seed"]))
        ref = f["reference_px"][()]
        verify(f, [("reference_px", ref)], path, "the file's header (sensor config, metadata, marker layout)")
        return ForceDataset(splits["train"], splits["test"], ref, json.loads(f.attrs["sensor_config"]),
                            json.loads(f.attrs["meta"]))


# ------------------------------------------------------------------ real recordings

_IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def _read_frames(source: Path):
    """Yield (name, RGB uint8 frame) from a folder of images (sorted by name) or a video."""
    import cv2

    if source.is_dir():
        files = sorted(p for p in source.iterdir() if p.suffix.lower() in _IMAGE_EXT)
        if not files:
            raise ValueError(f"folder {str(source)!r} holds no images ({', '.join(_IMAGE_EXT)})")
        for p in files:
            yield p.name, _decode(p, "image")
        return
    if not source.is_file():
        raise ValueError(f"{str(source)!r} is neither a folder of frames nor a video file")
    cap = cv2.VideoCapture(str(source))
    if not cap.isOpened():
        raise ValueError(f"cannot open video {str(source)!r}")
    k = 0
    try:
        while True:
            ok, img = cap.read()
            if not ok:
                break
            yield str(k), img[..., ::-1].copy()
            k += 1
    finally:
        cap.release()
    if k == 0:
        raise ValueError(f"video {str(source)!r} has no readable frames")


def read_image(path: str | Path, what: str = "image") -> np.ndarray:
    """One image file as an RGB uint8 array; ``ValueError`` naming ``what`` and the path when it
    is missing, not a file, empty, or not a readable image."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{what} {str(p)!r} " + ("is a folder, not an image" if p.is_dir() else "does not exist"))
    return _decode(p, what)


def _decode(p: Path, what: str) -> np.ndarray:
    import cv2

    data = np.fromfile(p, np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if img is None:
        raise ValueError(f"cannot read {what} {str(p)!r}: " + ("the file is empty" if not data.size else
                         f"not an image OpenCV decodes ({', '.join(_IMAGE_EXT)})"))
    return img[..., ::-1].copy()


def read_frames(source: str | Path):
    """Frames of a folder or video as (name, RGB uint8 array); see ``_read_frames``."""
    return _read_frames(Path(source))


LABEL_COLUMNS = ("frame", "t_s", "fx_n", "fy_n", "fz_n")


def read_labels(labels_csv: str | Path) -> dict[str, tuple[tuple[float, float, float, float], int, int]]:
    """The force labels of a recording: ``{frame: ((t_s, fx_n, fy_n, fz_n), texture id, line)}``.

    The CSV (``load_recording``) has a header with at least ``LABEL_COLUMNS`` (optional
    ``texture``) and one row per labelled frame, each with as many fields as the header.
    ``ValueError`` naming the file and the line: a missing or unreadable file, no header or no
    rows, a row with too few or too many fields, an empty frame name, a frame labelled twice,
    a value that is not a finite number, an unknown texture.
    """
    p = Path(labels_csv)
    name = repr(str(labels_csv))
    if not p.is_file():
        raise ValueError(f"labels {name} " + ("is a folder, not a CSV file" if p.is_dir() else "does not exist"))
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as err:
        raise ValueError(f"labels {name} are not a text CSV file (byte {err.start} is not UTF-8)") from None
    if "\0" in text:
        raise ValueError(f"labels {name} are not a text CSV file (they hold NUL bytes)")
    reader = csv.DictReader(io.StringIO(text, newline=""))
    try:
        header = reader.fieldnames
        if header is None:
            raise ValueError(f"labels {name} are empty; expected a header {','.join(LABEL_COLUMNS)}[,texture]")
        missing = [c for c in LABEL_COLUMNS if c not in header]
        if missing:
            raise ValueError(f"labels {name} must have the columns {list(LABEL_COLUMNS)} (optional: texture); "
                             f"{missing} missing from the header {header}")
        rows: dict[str, tuple[tuple[float, float, float, float], int, int]] = {}
        for r in reader:
            line = reader.line_num
            if None in r:  # fields beyond the header
                raise ValueError(f"{name} line {line}: {len(header) + len(r[None])} fields, the header has "
                                 f"{len(header)}")
            if any(v is None for v in r.values()):
                n = sum(v is not None for v in r.values())
                raise ValueError(f"{name} line {line}: {n} fields, the header has {len(header)}")
            frame = r["frame"].strip()
            if not frame:
                raise ValueError(f"{name} line {line}: empty frame name")
            try:
                vals = tuple(float(r[k]) for k in LABEL_COLUMNS[1:])
            except ValueError:
                raise ValueError(f"{name} line {line}: non-numeric value in {r}") from None
            if not all(map(math.isfinite, vals)):
                raise ValueError(f"{name} line {line}: NaN or inf in {r}")
            tex = (r.get("texture") or "").strip() or "none"
            if tex not in TEXTURE_CLASSES:
                raise ValueError(f"{name} line {line}: unknown texture {tex!r}; allowed: {', '.join(TEXTURE_CLASSES)}")
            if frame in rows:
                raise ValueError(f"{name} line {line}: frame {frame!r} is labelled twice (lines {rows[frame][2]} and "
                                 f"{line}); give one row per frame")
            rows[frame] = (vals, TEXTURE_CLASSES.index(tex), line)
    except csv.Error as err:
        raise ValueError(f"labels {name} line {reader.line_num}: not valid CSV ({err})") from None
    if not rows:
        raise ValueError(f"labels {name} hold a header but no rows")
    return rows


def load_recording(
    frames: str | Path,
    labels_csv: str | Path,
    reference: str | Path | None = None,
    n_markers: int = 39,
) -> tuple[ForceSplit, np.ndarray]:
    """Track a real recording and pair it with its force labels.

    Parameters
    ----------
    frames : path
        A folder of frames (sorted by file name) or a video file.
    labels_csv : path
        CSV with a header and one row per frame: ``frame`` (file name, or index for a video),
        ``t_s``, ``fx_n``, ``fy_n``, ``fz_n`` (force on the gel in the sensor frame: x right,
        y down the image, z out of the gel; pressing gives negative ``fz_n``), optional
        ``texture`` (a name of ``TEXTURE_CLASSES``).
    reference : path, optional
        No-contact image; default: the first frame.
    n_markers : int

    Returns
    -------
    ForceSplit of the labelled frames (in recording order) and the reference positions.
    """
    import cv2  # noqa: F401  (the frames are decoded with it)

    rows = read_labels(labels_csv)
    stream = _read_frames(Path(frames))
    tracker = None
    if reference is not None:
        tracker = MarkerTracker(read_image(reference, "reference image"), n_markers=n_markers)
    feats, forces, tex_ids, valid, ts = [], [], [], [], []
    used: set[str] = set()
    last: tuple[float, str] | None = None
    for name, img in stream:
        if tracker is None:
            tracker = MarkerTracker(img, n_markers=n_markers)
            used.update((name, Path(name).stem))  # the reference frame's label (if any) is not a sample
            continue
        if img.shape[:2] != tuple(tracker.shape):
            raise ValueError(
                f"frame {name!r} is {img.shape[1]} x {img.shape[0]} px; the reference is "
                f"{tracker.shape[1]} x {tracker.shape[0]}"
            )
        fld = tracker.update(img)
        key = name if name in rows else Path(name).stem
        if key not in rows:
            continue
        used.add(key)
        (t, fx, fy, fz), tid, line = rows[key]
        if last is not None and t < last[0]:
            raise ValueError(f"{str(labels_csv)!r} line {line}: t_s={t:g} s of frame {key!r} is before the previous "
                             f"frame's ({last[1]!r}, t_s={last[0]:g} s); t_s must not decrease along the recording")
        last = (t, key)
        feats.append(fld.feature())
        forces.append((fx, fy, fz))
        tex_ids.append(tid)
        valid.append(fld.frame_valid)
        ts.append(t)
    if not feats:
        raise ValueError(f"no frame of {str(frames)!r} matches a row of {str(labels_csv)!r} (column frame: file names "
                         "of the folder, or frame indices 0, 1, ... of a video)")
    unmatched = [(line, k) for k, (_, _, line) in rows.items() if k not in used]
    if unmatched:
        shown = ", ".join(f"{k!r} (line {line})" for line, k in sorted(unmatched)[:5])
        raise ValueError(f"{len(unmatched)} row(s) of {str(labels_csv)!r} label no frame of {str(frames)!r}: {shown}"
                         f"{', ...' if len(unmatched) > 5 else ''}; every label must name a frame of the recording")
    n = len(feats)
    split = ForceSplit(
        features=np.asarray(feats, np.float32),
        forces=np.asarray(forces, np.float32),
        torque_nm=np.full(n, np.nan, np.float32),
        texture_id=np.asarray(tex_ids, np.int8),
        valid=np.asarray(valid, bool),
        true_disp=np.full((n, 2 * n_markers), np.nan, np.float32),
        t_s=np.asarray(ts, float),
    )
    return split, tracker.reference_px.copy()
