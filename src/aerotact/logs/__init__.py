"""Flight logs: MCAP files (Foxglove SDK) and a live Foxglove view, read back with ``mcap``.

In: the flight loop's samples (pose, setpoint, forces, controller mode, texture belief,
tactile images, events), each with its sim time ``t`` [s]. Out: an ``.mcap`` file openable in
Foxglove, and/or a WebSocket server on localhost; ``read_log`` turns a file back into arrays;
``aerotact replay`` summarises and re-plots it. Topics, fields, units and frames: docs/logs.md
and ``aerotact.logs.topics``.
"""

from aerotact.logs.reader import (
    FlightLogData,
    ForceSeries,
    ImageSeries,
    LogFormatError,
    ModeSeries,
    PoseSeries,
    TextureSeries,
    TopicInfo,
    read_log,
)
from aerotact.logs.replay import plot_replay, summarize
from aerotact.logs.writer import FlightLog, ForceValue, StaticFrames

__all__ = [
    "FlightLog", "StaticFrames", "ForceValue", "read_log", "FlightLogData", "PoseSeries", "ForceSeries",
    "ModeSeries", "TextureSeries", "ImageSeries", "TopicInfo", "LogFormatError", "summarize", "plot_replay",
]
