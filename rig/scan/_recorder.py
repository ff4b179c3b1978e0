"""The sensor's recorder.

A thread that reads the sensor port, parses its frames (:class:`rig.FrameParser`) and
appends them to the scan (:class:`ScanWriter`) as they come, with the host time each chunk
arrived.
"""

from __future__ import annotations

import threading

import numpy as np

from .._clock import clock_of
from .._errors import ConnectionLost
from ..sensor._stream import FrameParser
from ._record import ScanWriter, sample_dtype

__all__ = ["SensorRecorder"]


class SensorRecorder(threading.Thread):
    """Reads the sensor port, parses frames and appends them to the scan as they come.

    Frames count only after the sketch's header (opening the port reboots the board,
    so anything before it is stale). ``error`` holds what stopped it, if anything.

    Parameters
    ----------
    port : serial.Serial-like
        The sensor's port, open.
    writer : ScanWriter
        Where the samples go.
    strips : int
        The sensor's strips.
    clock : object, optional
        The port's clock (:func:`rig.clock_of`; default: the port's own).
    """

    def __init__(self, port, writer: ScanWriter, strips: int, clock=None) -> None:
        super().__init__(name="sensor-recorder", daemon=True)
        self.port = port
        #: the port's clock (:func:`rig.clock_of`); on a virtual rig's simulated time it
        #: waits for what this reader has recorded
        self.clock = clock if clock is not None else clock_of(port)
        self.clock.attach(port)
        self.clock.stream(port)
        self.writer = writer
        self.strips = strips
        self.parser = FrameParser(strips)
        self.count = 0
        self.header = threading.Event()
        self.error: Exception | None = None
        #: host time of the last read that left nothing waiting: what the sensor had
        #: sent by then is in (a lagging reader's frames were sampled long before)
        self.caught_up: float | None = None
        self._halt = threading.Event()
        self._last_t = 0
        self._wraps = 0
        self._boot = 0  #: the header the recorded frames follow

    def run(self) -> None:
        """Read, parse and record until stopped or the port fails (then ``error``)."""
        dt = sample_dtype(self.strips)
        try:
            while not self._halt.is_set():
                data = self.port.read(max(1, min(self.port.in_waiting or 1, 1 << 16)))
                if not data:
                    continue
                try:
                    self._record(data, dt)
                finally:
                    self.clock.consumed(self.port, len(data))
        except Exception as err:  # an unplugged cable, a closed port: the runner reports it
            self.error = self.clock.failed(self.port, err)
        finally:
            self.clock.stream(self.port, False)  # nobody records it any more

    def _record(self, data: bytes, dt) -> None:
        """One chunk of the stream parsed and appended to the scan.

        Once frames are recorded, a later header means the board rebooted (its clock and
        seq start again): the frames of the recorded boot in this chunk are kept, then the
        session ends (whatever chunks the stream came in).
        """
        host = self.clock.now()
        seq, t_us, adc, boots = self.parser.records(data)
        if self.parser.rate_hz is not None:
            self.header.set()
        if self.count:
            boot = self._boot
        else:  # before the first recorded frame a later header supersedes an earlier one
            boot = self.parser.headers  # (a stale boot's bytes, an open that reset twice)
        mine = boots == boot
        if mine.any() and self.header.is_set():
            self._boot = boot
            rec = np.zeros(int(mine.sum()), dtype=dt)
            rec["session"] = self.writer.session
            rec["host"] = host
            rec["seq"] = seq[mine]
            rec["adc"] = adc[mine]
            rec["t_us"] = self._unwrap(t_us[mine])
            self.writer.samples(rec)
            self.count += len(rec)
            if not self.port.in_waiting:
                self.caught_up = host
        if self.count and self.parser.headers != self._boot:
            raise ConnectionLost(
                "the sensor rebooted in the middle of the session (its clock "
                "restarted); a power glitch or a reset"
            )

    def _unwrap(self, t: np.ndarray) -> np.ndarray:
        """micros() wraps every 2^32 us (71.6 min); keep the board's time monotonic."""
        if not len(t):
            return t
        # a wrap is a fall of more than half the range from one frame to the next
        prev = np.concatenate(([self._last_t % (1 << 32)], t[:-1]))
        wraps = self._wraps + np.cumsum(t < prev - (1 << 31))
        out = t + wraps * (1 << 32)
        self._wraps, self._last_t = int(wraps[-1]), int(out[-1])
        return out

    def stop(self) -> None:
        """Stop reading and wait (2 s at most) for the thread to end."""
        self._halt.set()
        self.join(timeout=2)
