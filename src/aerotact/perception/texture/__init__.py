"""Contact and texture recognition from the full GelSight RGB image (paper Sec. III-B-2).

In:  camera frames, (H, W, 3) uint8 RGB exactly as the sensor delivers them (240 x 320 at 30 Hz).
Out: per frame a :class:`TextureEstimate`: the class likelihoods ``p_k`` (7: ``none`` + six
     textures, ``TEXTURE_CLASSES`` order), the temporal belief ``s_k``, the texture (argmax of
     ``s_k``), the contact state and a contact event with the force-control switch ``lambda``.

Modules
-------
``model``     ``TextureClassifier``: torchvision ResNet18 (``num_classes=7``, trained from scratch
              or from a local weights file) + its preprocessing: resize the full frame and the
              sensor's no-contact reference to the model input size (``cv2.INTER_AREA``; 120 x 160
              keeps the texture at 0.11 mm/px), take their difference and scale it per channel
              with the training set's std (``input_mode "difference"``; ``"raw"`` models read the
              frame alone); the model file.
``train``     ``train_classifier``: seeded training (AdamW, one-cycle LR, light photometric/shift
              augmentation, early stopping on validation accuracy, checkpoint and resume).
``export``    ``export_onnx``: the network (softmax included) as ONNX; ``quantize_onnx``: int8 (``calibration_frames``).
``runtime``   the real-time path: ``OnnxTextureModel`` (the ONNX network on onnxruntime);
              ``TemporalBelief``: ``s_{k+1} = normalise(5 s_k + p_k)`` (the paper's ``f``), i.e. an
              exponential moving average ``s_{k+1} = (5/6) s_k + (1/6) p_k`` of probability vectors;
              contact: ``perception.contact.ContactDetector`` on ``p_contact = 1 - p_none``
              (``TextureContactConfig``), emitting ``ContactEvent`` (``lambda`` = 1 in contact);
              ``TextureRecognizer``: all of these, frame by frame; ``TextureWorker``: its network
              on a thread of its own, one frame behind (the same estimates).
``evaluate``  per-frame accuracy and confusion matrix, latency, accuracy on contact sequences.

Importing the package imports neither PyTorch nor onnxruntime: each is imported by the code
that runs it (the ONNX runtime path never imports PyTorch).
"""

from aerotact.perception.texture.evaluate import (
    classification_metrics,
    median_ms_per_frame,
    plot_confusion,
    predict_split,
    sequence_accuracy,
)
from aerotact.perception.texture.export import calibration_frames, export_onnx, quantize_onnx
from aerotact.perception.texture.model import (
    DEFAULT_INPUT_SIZE,
    FRAME_SHAPE,
    INPUT_MODES,
    MODEL_FORMAT,
    TextureClassifier,
    build_resnet18,
    check_frames,
    normalise,
    parse_input_size,
    resize_frames,
)
from aerotact.perception.texture.runtime import (
    OnnxTextureModel,
    TemporalBelief,
    TextureEstimate,
    TextureRecognizer,
    TextureWorker,
    load_model,
)
from aerotact.perception.texture.train import TRAIN_PRESETS, FrameSource, TrainConfig, train_classifier

__all__ = [
    "MODEL_FORMAT",
    "DEFAULT_INPUT_SIZE",
    "FRAME_SHAPE",
    "INPUT_MODES",
    "FrameSource",
    "TRAIN_PRESETS",
    "TrainConfig",
    "TextureClassifier",
    "OnnxTextureModel",
    "TemporalBelief",
    "TextureEstimate",
    "TextureRecognizer",
    "TextureWorker",
    "load_model",
    "parse_input_size",
    "check_frames",
    "resize_frames",
    "normalise",
    "build_resnet18",
    "train_classifier",
    "calibration_frames",
    "export_onnx",
    "quantize_onnx",
    "classification_metrics",
    "plot_confusion",
    "median_ms_per_frame",
    "predict_split",
    "sequence_accuracy",
]
