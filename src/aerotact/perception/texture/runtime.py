"""Frame-by-frame texture and contact recognition: the real-time path.

In:  camera frames, (H, W, 3) uint8 RGB (240 x 320 at 30 Hz), or per-frame class likelihoods.
Out: per frame a :class:`TextureEstimate` (likelihoods ``p_k``, temporal belief ``s_k``, the
     texture, the contact state and event, the force-control switch ``lambda``).

:class:`OnnxTextureModel` runs the exported network on onnxruntime (PyTorch is not imported);
:func:`load_model` also reads a ``.pt`` file (:class:`~aerotact.perception.texture.model.TextureClassifier`,
eager PyTorch). :class:`TemporalBelief` accumulates the likelihoods during one contact;
:class:`TextureRecognizer` wires network, contact detector and belief together;
:class:`TextureWorker` runs its network on batches of frames and on a thread of its own, so
that a frame's inference overlaps what follows it (the controller's ticks, the simulation).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aerotact.perception.contact import ContactDetector, ContactEvent, TextureContactConfig
from aerotact.files import header_text, payload_sha256
from aerotact.perception.texture.model import (
    ReferencedInput,
    TextureClassifier,
    check_frames,
    check_header,
)
from aerotact.types import TEXTURE_CLASSES, fast_init

__all__ = ["OnnxTextureModel", "load_model", "onnx_sha256", "TemporalBelief", "TextureEstimate", "TextureRecognizer",
           "TextureWorker"]

_ONNX_METADATA_FIELD = 14  # ModelProto.metadata_props (onnx.proto)


def _varint(data, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        if i >= len(data):
            raise ValueError("truncated protobuf varint")
        b = data[i]
        value |= (b & 0x7F) << shift
        i += 1
        if b < 0x80:
            return value, i
        shift += 7


def _top_level_fields(data: bytes):
    """``(field number, raw bytes)`` of each top-level field of a serialised protobuf message."""
    view = memoryview(data)
    i = 0
    while i < len(view):
        start = i
        key, i = _varint(view, i)
        wire = key & 7
        if wire == 0:
            _, i = _varint(view, i)
        elif wire == 2:
            n, i = _varint(view, i)
            i += n
        elif wire in (1, 5):
            i += 8 if wire == 1 else 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        if i > len(view):
            raise ValueError("truncated protobuf field")
        yield key >> 3, view[start:i]


def onnx_sha256(data: bytes, header: dict) -> str:
    """SHA-256 of an ONNX model's payload: every top-level field of its ``ModelProto`` except
    the metadata (the graph, opsets, producer: the bytes as stored), and the aerotact header in
    the metadata (without its ``sha256``). Needs neither ``onnx`` nor PyTorch.

    Raises
    ------
    ValueError
        ``data`` is not a well-formed protobuf message.
    """
    fields = [(f"field{n}", raw) for n, raw in _top_level_fields(data) if n != _ONNX_METADATA_FIELD]
    return payload_sha256([("header", header_text(header)), *fields])


def session_options(num_threads: int):
    """onnxruntime's options for the texture network: ``num_threads`` intra-op threads, one
    inter-op thread, sequential execution, every graph optimisation."""
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = int(num_threads)
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return so


class OnnxTextureModel(ReferencedInput):
    """The exported classifier on onnxruntime (the real-time path).

    Its preprocessing (the input mode and the sensor reference: ``set_reference``) is the
    one of :class:`~aerotact.perception.texture.model.TextureClassifier`, from the header.

    Parameters
    ----------
    path : path
        ONNX file from :func:`export_onnx` / :func:`quantize_onnx`.
    num_threads : int
        ``intra_op_num_threads`` (1 inter-op thread, sequential execution).
    classes, input_size, input_mode : optional
        Required classes / input size / input mode (``ValueError`` when the model differs).
    providers : list of str, optional
        Default: CPU.
    """

    def __init__(self, path: str | Path, num_threads: int = 2, classes: Sequence[str] | None = None,
                 input_size: Sequence[int] | None = None, providers: list | None = None,
                 input_mode: str | None = None):
        import onnxruntime as ort

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"ONNX model {str(path)!r} does not exist")
        data = path.read_bytes()
        try:
            self.session = ort.InferenceSession(data, session_options(num_threads),
                                                providers=providers or ["CPUExecutionProvider"])
        except Exception as exc:  # noqa: BLE001 - onnxruntime raises its own types
            raise ValueError(f"{str(path)!r} is not a loadable ONNX model: {exc}") from exc
        props = self.session.get_modelmeta().custom_metadata_map
        try:
            h = {k: json.loads(v) for k, v in props.items()}
        except json.JSONDecodeError as exc:
            raise ValueError(f"{str(path)!r} has unreadable metadata: {exc}") from exc
        check_header(h, classes, input_size, repr(str(path)), input_mode)
        if onnx_sha256(data, h) != h.get("sha256"):
            raise ValueError(f"{str(path)!r} fails its checksum: the network or the header were changed or damaged "
                             "after it was exported")
        self.header = h
        self.path = path
        self.name = repr(str(path))
        self.input_mode = h["input_mode"]
        self.classes = tuple(h["classes"])
        self.input_size = tuple(h["input_size"])
        self.frame_shape = tuple(h["frame_shape"])
        self.mean, self.std = tuple(h["mean"]), tuple(h["std"])

    def predict_proba(self, frames: np.ndarray, batch_size: int = 64, reference: np.ndarray | None = None) -> np.ndarray:
        """Class likelihoods for (H, W, 3) or (N, H, W, 3) uint8 frames -> (N, C) float32;
        ``reference`` as :meth:`preprocess`."""
        return self.predict_input(self.preprocess(frames, reference), batch_size)

    def predict_input(self, x: np.ndarray, batch_size: int = 64) -> np.ndarray:
        """Class likelihoods of preprocessed input (N, 3, h, w) float32 -> (N, C) float32."""
        out = [self.session.run(None, {"x": x[lo:lo + batch_size]})[0] for lo in range(0, len(x), batch_size)]
        if len(out) == 1:  # one copy (onnxruntime's array is a view of its own buffer: not kept)
            return np.array(out[0], dtype=np.float32)
        return np.concatenate(out).astype(np.float32)


def load_model(path: str | Path, num_threads: int = 2, classes: Sequence[str] | None = TEXTURE_CLASSES,
               input_size: Sequence[int] | None = None, input_mode: str | None = None):
    """A ``.onnx`` file -> :class:`OnnxTextureModel`; a ``.pt`` file -> :class:`TextureClassifier`."""
    p = Path(path)
    if p.suffix.lower() == ".onnx":
        return OnnxTextureModel(p, num_threads, classes, input_size, input_mode=input_mode)
    return TextureClassifier.load(p, classes, input_size, input_mode=input_mode)


# ---------------------------------------------------------------------------- temporal belief


class TemporalBelief:
    """The paper's accumulation of per-frame likelihoods during one contact.

    ``s_{k+1} = f(s_k, p_k) / |f(s_k, p_k)|_1`` with ``f(s, p) = memory * s + p`` (paper:
    memory = 5). For probability vectors this is the exponential moving average
    ``s_{k+1} = w s_k + (1 - w) p_k``, ``w = memory / (memory + 1)`` = 5/6, so after ``k``
    frames ``s_k = w^k s_0 + (1 - w) sum_{j=1..k} w^(k-j) p_j`` (time constant ~5.5 frames,
    0.18 s at 30 Hz). The first frame after a reset sets ``s_0 = p_0``.

    Parameters
    ----------
    n_classes : int
    memory : float
        Weight of the past (> 0).
    """

    def __init__(self, n_classes: int = len(TEXTURE_CLASSES), memory: float = 5.0):
        if not memory > 0:
            raise ValueError(f"memory={memory} must be > 0")
        self.n_classes, self.memory = int(n_classes), float(memory)
        self.s: np.ndarray | None = None
        self.k = 0

    def reset(self) -> None:
        """Forget the accumulated belief (call when contact ends)."""
        self.s, self.k = None, 0

    def update(self, p: np.ndarray) -> np.ndarray:
        """Accumulate one likelihood vector ``p`` (C,) (>= 0, not all 0) -> belief ``s`` (C,), sums to 1."""
        p = np.asarray(p, np.float64).reshape(-1)
        if p.shape != (self.n_classes,) or not np.all(np.isfinite(p)) or (p < 0).any() or p.sum() <= 0:
            raise ValueError(f"likelihood must be {self.n_classes} finite values >= 0, not all 0; got {p}")
        p = p / p.sum()
        # s_{k+1} = f(s_k, p_k) = 5 s_k + p_k, normalised
        s = p if self.s is None else self.memory * self.s + p
        self.s = s / s.sum()
        self.k += 1
        return self.s.copy()

    @property
    def argmax(self) -> int:
        """Index of the most likely class (-1 before the first update)."""
        return -1 if self.s is None else int(np.argmax(self.s))


@fast_init
@dataclass(frozen=True, slots=True)
class TextureEstimate:
    """The recogniser's output for one frame.

    Attributes
    ----------
    t_s : float
        Frame time [s].
    probs : (C,) float32
        Per-frame likelihoods ``p_k``.
    belief : (C,) float64
        Temporal belief ``s_k`` during contact; one-hot ``none`` out of contact.
    texture : str
        ``classes[argmax(belief)]`` (``"none"`` out of contact).
    texture_id : int
    p_contact : float
        ``1 - p_none`` of this frame.
    in_contact : bool
    lambda_ : int
        Force-motion switch for the controller (1 in contact).
    event : ContactEvent or None
        Set on the frame where the contact state switched.
    """

    t_s: float
    probs: np.ndarray
    belief: np.ndarray
    texture: str
    texture_id: int
    p_contact: float
    in_contact: bool
    lambda_: int
    event: ContactEvent | None = None


class TextureRecognizer:
    """Frame-by-frame contact and texture recognition (network + contact detector + belief).

    The frames seen while a contact start is pending (the dwell) are buffered and fed to the
    belief when the contact is confirmed, so the belief covers the whole contact; it is reset
    when contact ends.

    A model with referenced input (``input_mode "difference"``) reads every frame relative to
    the sensor's no-contact reference: the one given (``reference``, :meth:`set_reference`;
    the tactile pipeline hands it the tracker's), else the first frame it sees, taken as the
    reference as the marker tracker takes its own at start. :meth:`reset` keeps it.

    Parameters
    ----------
    model : OnnxTextureModel, TextureClassifier or path
        A path loads ``.onnx`` with onnxruntime (``num_threads``) or ``.pt`` with PyTorch.
    memory : float
        Belief weight of the past (paper: 5).
    contact : TextureContactConfig
        Thresholds on ``p_contact`` and the dwell of the recogniser's contact state.
    frame_rate_hz : float
        Used for frame times when :meth:`update` gets no ``t_s``.
    num_threads : int
    reference : (H, W, 3) uint8, optional
        The sensor's no-contact frame (referenced models only).
    """

    def __init__(self, model, memory: float = 5.0, contact: TextureContactConfig | None = None,
                 frame_rate_hz: float = 30.0, num_threads: int = 2, reference: np.ndarray | None = None):
        if isinstance(model, (str, Path)):
            model = load_model(model, num_threads)
        self.model = model
        self.referenced = bool(getattr(model, "referenced", False))
        self.has_reference = False
        if reference is not None:
            self.set_reference(reference)
        self.classes = tuple(model.classes)
        if "none" not in self.classes:
            raise ValueError(f"the model's classes {list(self.classes)} have no 'none' (no contact) class")
        self.none_id = self.classes.index("none")
        self.belief = TemporalBelief(len(self.classes), memory)
        self.detector = ContactDetector(contact or TextureContactConfig())
        self.frame_rate_hz = float(frame_rate_hz)
        self.reset()

    def set_reference(self, reference: np.ndarray) -> None:
        """Take ``reference`` (H, W, 3) uint8 as the sensor's no-contact frame (``ValueError``
        for a raw model, naming it, or a frame of another size or layout)."""
        self.model.set_reference(reference)
        self.has_reference = True

    def reset(self) -> None:
        """Forget the contact state and belief (not the reference)."""
        self.belief.reset()
        self.detector.reset()
        self._pending: list[np.ndarray] = []
        self._k = 0

    def update(self, frame: np.ndarray, t_s: float | None = None) -> TextureEstimate:
        """Process one camera frame (H, W, 3) uint8 taken at ``t_s`` [s]."""
        f = np.asarray(frame)
        if f.ndim != 3:
            raise ValueError(f"update takes one frame (H, W, 3) uint8, got shape {f.shape}")
        if self.referenced and not self.has_reference:
            self.set_reference(f)
        p = self.model.predict_proba(f)[0]
        return self.update_probs(p, t_s)

    def update_probs(self, p: np.ndarray, t_s: float | None = None) -> TextureEstimate:
        """As :meth:`update` from a precomputed likelihood vector ``p`` (C,)."""
        t = self._k / self.frame_rate_hz if t_s is None else float(t_s)
        self._k += 1
        p = np.asarray(p, np.float32)
        # np.clip(1 - p_none, 0, 1) of the float32 value, in Python (np.clip's layers cost ~70 us
        # cold at 30 Hz); a NaN stays NaN, as np.clip leaves it
        c = float(1.0 - p[self.none_id])
        p_contact = 0.0 if c < 0.0 else 1.0 if c > 1.0 else c
        was = self.detector.in_contact
        ev = self.detector.update(p_contact, t)
        if self.detector.in_contact:
            if not was:
                self.belief.reset()
                for q in self._pending:
                    self.belief.update(q)
                self._pending = []
            s = self.belief.update(p)
        else:
            if was:
                self.belief.reset()
            if self.detector.pending_since is not None:
                self._pending.append(p)
            else:
                self._pending = []
            s = np.zeros(len(self.classes))
            s[self.none_id] = 1.0
        tid = int(s.argmax())
        return TextureEstimate(t, p, s, self.classes[tid], tid, p_contact, self.detector.in_contact,
                               self.detector.lambda_, ev)


class TextureWorker:
    """A :class:`TextureRecognizer` whose network runs on batches of frames, on a thread of its own.

    :meth:`submit` keeps a frame; every ``batch`` frames it runs the network on them at once
    (one onnxruntime call: its weights are read once for the batch, the convolutions work on
    larger matrices) and returns the estimates that are ready, in frame order; :meth:`close`
    runs the frames still kept and returns the last estimates. The belief and the contact state
    are updated on the caller's thread in the order of the frames, so every estimate is the
    recogniser's frame by frame, bit for bit, wherever the network's likelihoods of a frame do
    not depend on the frames beside it in the batch (onnxruntime on the CPU, fp32 and int8: so on
    these machines, ``tests/perception/texture/test_worker.py``; a ``.pt`` network batched agrees
    at rounding level, as PyTorch picks its convolutions by the batch). What changes is when an
    estimate is ready:

    - ``threaded`` (default): the batch runs on the worker thread and its estimates come with
      the submission of the next batch (or :meth:`collect`): a frame's estimate is ``batch`` to
      ``2 batch - 1`` frames late (one frame, 33 ms at 30 Hz, for ``batch`` 1). Onboard, the
      9-18 ms network then no longer stalls the 300 Hz controller tick that receives the frame;
      in the simulation it runs beside the physics (onnxruntime releases the GIL).
    - not ``threaded``: the batch runs in :meth:`submit`, on the caller's thread; a frame's
      estimate is 0 to ``batch - 1`` frames late (``batch`` 1: the recogniser itself).

    Parameters
    ----------
    recognizer : TextureRecognizer
    batch : int
        Frames per network call (>= 1).
    threaded : bool
    """

    def __init__(self, recognizer: TextureRecognizer, batch: int = 1, threaded: bool = True):
        if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1:
            raise ValueError(f"batch={batch!r} must be an integer >= 1 (frames per network call)")
        self.recognizer = recognizer
        self.batch, self.threaded = int(batch), bool(threaded)
        self._pool: ThreadPoolExecutor | None = None
        self._inflight: tuple[Future, list] | None = None
        self._frames: np.ndarray | None = None  # (batch, H, W, 3) uint8, filled up to len(self._times)
        self._times: list = []

    @property
    def classes(self) -> tuple[str, ...]:
        return self.recognizer.classes

    @property
    def referenced(self) -> bool:
        return self.recognizer.referenced

    def set_reference(self, reference: np.ndarray) -> None:
        """As :meth:`TextureRecognizer.set_reference`, with no frame kept or in flight
        (``RuntimeError``: :meth:`close` or :meth:`reset` first; a frame keeps its reference)."""
        if self._inflight is not None or self._times:
            raise RuntimeError("set_reference with frames kept or in flight: close() or reset() first")
        self.recognizer.set_reference(reference)

    def reset(self) -> None:
        """Drop the frames kept and the batch in flight (their estimates, or their error, are not
        wanted) and reset the recogniser."""
        inflight, self._inflight = self._inflight, None
        self._times = []
        if inflight is not None:
            inflight[0].exception()  # waits for the thread to finish it; the outcome is dropped
        self.recognizer.reset()

    def submit(self, frame: np.ndarray, t_s: float | None = None) -> list[TextureEstimate]:
        """Keep ``frame`` (H, W, 3) uint8 taken at ``t_s`` [s] (a copy: the caller may reuse its
        buffer); return the estimates ready now, in frame order (often none). A frame of
        another rank, dtype or size than the model's is refused here (``ValueError``, nothing
        is kept); an error of the network itself is raised by the call that collects its
        batch, naming its frames' times."""
        rec = self.recognizer
        f = np.asarray(frame)
        if f.ndim != 3:
            raise ValueError(f"submit takes one frame (H, W, 3) uint8, got shape {f.shape}")
        check_frames(f, getattr(rec.model, "frame_shape", None))
        if self._times and f.shape != self._frames.shape[1:]:
            raise ValueError(f"frame shape {f.shape} differs from the frames kept, {self._frames.shape[1:]}")
        if rec.referenced and not rec.has_reference:
            rec.set_reference(f)
        if not self._times:
            self._frames = np.empty((self.batch, *f.shape), np.uint8)  # a new buffer: the last one may be in flight
        self._frames[len(self._times)] = f
        self._times.append(t_s)
        if len(self._times) < self.batch:
            return []
        return self._run_kept()

    def _take_kept(self) -> tuple[np.ndarray, list]:
        """The frames kept (n, H, W, 3) and their times, no longer kept."""
        frames, times = self._frames[:len(self._times)], self._times
        self._times = []
        return frames, times

    def _run_here(self) -> list[TextureEstimate]:
        """Run the frames kept on the caller's thread; their estimates."""
        frames, times = self._take_kept()
        return self._estimates(self._call(frames, times), times)

    def _run_kept(self) -> list[TextureEstimate]:
        """Run the frames kept (threaded: start them, after collecting the batch in flight)."""
        if not self.threaded:
            return self._run_here()
        frames, times = self._take_kept()
        ready = self.collect()
        if self._pool is None:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="texture", initializer=_same_thread_limits,
                                            initargs=_thread_limits())
        self._inflight = (self._pool.submit(self._call, frames, times), times)
        return ready

    def _call(self, frames: np.ndarray, times: list) -> np.ndarray:
        """The network on (n, H, W, 3) frames -> (n, C) likelihoods, an error naming the frames."""
        try:
            p = self.recognizer.model.predict_proba(frames)
        except Exception as exc:
            if hasattr(exc, "add_note"):  # Python >= 3.11
                which = f"frame of t = {times[0]} s" if len(times) == 1 else \
                    f"{len(times)} frames of t = {times[0]} to {times[-1]} s"
                where = " (on the recogniser's thread)" if self.threaded else ""
                exc.add_note(f"(the texture network on the {which}){where}")
            raise
        if np.shape(p)[0] != len(times):
            raise RuntimeError(f"the texture network returned {np.shape(p)[0]} likelihood vectors for "
                               f"{len(times)} frames")
        return p

    def _estimates(self, p: np.ndarray, times: list) -> list[TextureEstimate]:
        return [self.recognizer.update_probs(q, t) for q, t in zip(p, times)]

    def collect(self) -> list[TextureEstimate]:
        """The estimates of the batch in flight (waiting for its network), in frame order; none
        if there is none (frames kept but not yet started stay kept)."""
        if self._inflight is None:
            return []
        fut, times = self._inflight
        self._inflight = None
        return self._estimates(fut.result(), times)

    def close(self) -> list[TextureEstimate]:
        """The batch in flight, then the frames still kept (a partial batch, run on the caller's
        thread), their estimates in frame order; the thread stopped (a later :meth:`submit`
        starts another). Where the network fails, the error is raised and the frames still
        kept are dropped too."""
        try:
            out = self.collect()
            if self._times:
                out += self._run_here()
            return out
        finally:
            self._times = []
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None


def _thread_limits() -> tuple:
    """The calling thread's BLAS/OpenMP thread counts (threadpoolctl) and PyTorch's, if loaded."""
    import sys

    from threadpoolctl import threadpool_info

    torch = sys.modules.get("torch")
    return threadpool_info(), (torch.get_num_threads() if torch is not None else None)


def _same_thread_limits(info: list, torch_threads: int | None) -> None:
    """On the worker thread: the creating thread's limits (threadpoolctl's and OpenMP's apply per
    thread, and a new thread starts at the libraries' defaults), so that a ``.pt`` network uses
    the threads the synchronous recogniser would have."""
    import sys

    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=info)
    torch = sys.modules.get("torch")
    if torch is not None and torch_threads is not None:
        torch.set_num_threads(torch_threads)
