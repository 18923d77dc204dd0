"""Topic names, frame names and the JSON schemas of an aerotact flight log.

One place for the vocabulary shared by the writer (``FlightLog``), the reader (``read_log``)
and ``aerotact replay``; ``docs/logs.md`` describes every field.

Every message's MCAP ``log_time`` is the SIM time in integer nanoseconds since the start of
the run (not wall-clock time), so a log opened in Foxglove starts at 1970-01-01 00:00:00 and
its clock reads simulated seconds.
"""

from __future__ import annotations

__all__ = [
    "TOPIC_POSE", "TOPIC_SETPOINT", "TOPIC_TF", "TOPIC_MODE", "TOPIC_TEXTURE", "TOPIC_IMAGE",
    "TOPIC_EVENTS", "FORCE_TOPICS", "AEROTACT_TOPICS", "FRAME_WORLD", "FRAME_BODY", "FRAME_FT",
    "FRAME_TIP", "SCHEMAS", "LOG_LEVELS", "META_NAME",
]

TOPIC_POSE = "/vehicle/pose"
TOPIC_SETPOINT = "/setpoint/pose"
TOPIC_TF = "/tf"
TOPIC_MODE = "/controller/mode"
TOPIC_TEXTURE = "/texture/belief"
TOPIC_IMAGE = "/gelsight/image"
TOPIC_EVENTS = "/events"
# Force sources (the keyword of ``FlightLog.forces``) -> topic.
FORCE_TOPICS: dict[str, str] = {
    "ft": "/force/ft",
    "tactile": "/force/tactile",
    "fused": "/force/fused",
    "truth": "/force/true",
    "used": "/force/used",
}
AEROTACT_TOPICS: tuple[str, ...] = (
    TOPIC_POSE, TOPIC_SETPOINT, TOPIC_TF, *FORCE_TOPICS.values(), TOPIC_MODE, TOPIC_TEXTURE,
    TOPIC_IMAGE, TOPIC_EVENTS,
)

# TF tree: world -> base_link (body B, FLU, origin at the CoM) -> ft_sensor (frame E at the rod
# base, where the F/T site is) -> gelsight (frame E at the pad apex).
FRAME_WORLD = "world"
FRAME_BODY = "base_link"
FRAME_FT = "ft_sensor"
FRAME_TIP = "gelsight"

# Name of the metadata record the writer adds on opening (versions, conventions).
META_NAME = "aerotact"

# foxglove.Log levels by name (the numbers of the foxglove.LogLevel enum).
LOG_LEVELS: dict[str, int] = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}

_num = {"type": ["number", "null"]}

# JSON schemas of the JSON topics (draft 2020-12 subset; Foxglove uses them to list fields).
SCHEMAS: dict[str, dict] = {
    "force": {
        "title": "aerotact.Force",
        "description": "Contact force on the GelSight pad (acting on the pad), frame E "
                       "(z along the rod into the wall) [N]; push = force pressing into the wall "
                       "along its normal [N]. null: not available.",
        "type": "object",
        "properties": {"t": {"type": "number"}, "x": _num, "y": _num, "z": _num, "push": _num},
    },
    "mode": {
        "title": "aerotact.ControllerMode",
        "description": "Mission phase, contact-triggered switch lambda in {0,1} (1: force "
                       "control), marker-based contact flag, abort reason ('' if none).",
        "type": "object",
        "properties": {"t": {"type": "number"}, "phase": {"type": "string"},
                       "phase_id": {"type": "integer"}, "lam": {"type": "number"},
                       "in_contact": {"type": "boolean"}, "abort_reason": {"type": "string"}},
    },
    "texture": {
        "title": "aerotact.TextureBelief",
        "description": "Texture classifier output of the latest frame (prob), the temporal "
                       "belief (belief), both keyed by class name, and the belief's label.",
        "type": "object",
        "properties": {"t": {"type": "number"}, "label": {"type": "string"},
                       "label_id": {"type": "integer"}, "confidence": _num,
                       "prob": {"type": "object", "additionalProperties": _num},
                       "belief": {"type": "object", "additionalProperties": _num}},
    },
}
