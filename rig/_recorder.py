"""The sensor's recorder.

A thread that reads the sensor port, parses its frames (:class:`rig.FrameParser`) and
appends them to the scan (:class:`ScanWriter`) as they come, with the host time each chunk
arrived.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from ._errors import ConnectionLost
from ._record import ScanWriter, sample_dtype
from ._sensor import FrameParser

__all__ = ["SensorRecorder"]


class SensorRecorder(threading.Thread):
    """Reads the sensor port, parses frames and appends them to the scan as they come.

    Frames count only after the sketch's header (opening the port reboots the board,
    so anything before it is stale). ``error`` holds what stopped it, if anything.
    """

    def __init__(self, port, writer: ScanWriter, strips: int) -> None:
        super().__init__(name="sensor-recorder", daemon=True)
        self.port = port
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
        dt = sample_dtype(self.strips)
        try:
            while not self._halt.is_set():
                data = self.port.read(max(1, min(self.port.in_waiting or 1, 1 << 16)))
                if not data:
                    continue
                host = time.monotonic()
                seq, t_us, adc, boots = self.parser.records(data)
                boot = self.parser.headers
                if self.count and boot != self._boot:  # its clock and seq start again
                    raise ConnectionLost(
                        "the sensor rebooted in the middle of the session (its clock "
                        "restarted); a power glitch or a reset"
                    )
                if self.parser.rate_hz is not None:
                    self.header.set()
                # before the first recorded frame a later header supersedes an earlier
                # one (a stale boot's bytes, or an open that reset the board twice)
                mine = boots == boot
                if not mine.any() or not self.header.is_set():
                    continue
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
        except Exception as err:  # an unplugged cable, a closed port: the runner reports it
            self.error = err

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
        self._halt.set()
        self.join(timeout=2)
