"""The sensor's stream: the sketch's wire protocol (frames, header, checksum) and DAQ files."""

from ._stream import DAQError, Frame, FrameParser, encode_frames, encode_header, iter_daq, read_daq

__all__ = [
    "DAQError",
    "Frame",
    "FrameParser",
    "encode_frames",
    "encode_header",
    "iter_daq",
    "read_daq",
]
