"""A virtual motion controller (GRBL 1.1 or Marlin) on a real pseudo-terminal.

The driver's real pyserial code talks to it unchanged: the controller runs in a
thread on the master side of ``os.openpty()``; clients open the slave's path like
any serial device. Motion runs at the commanded feed rates (optionally sped up), and
faults can be injected: dropped or garbled replies, delays, an alarm or a
disconnect after a given number of lines.
"""

from __future__ import annotations

import math
import os
import re
import select
import threading
import time
from dataclasses import dataclass

from ._framing import xor8
from ._pty import Pty

__all__ = ["Faults", "VirtualController"]

_WORD = re.compile(r"([A-Z])([-+]?\d*\.?\d+)")


@dataclass(frozen=True)
class Faults:
    """Faults to inject (None: never)."""

    drop_reply_every: int | None = None  #: swallow the reply to every Nth line
    garble_reply_every: int | None = None  #: corrupt the reply to every Nth line
    delay_s: float = 0.0  #: before every reply
    alarm_after_lines: int | None = None  #: ALARM:1 (hard limit) after N lines
    disconnect_after_lines: int | None = None  #: close the port after N lines
    drop_frame_every: int | None = None  #: the sensor loses every Nth frame
    garble_frame_every: int | None = None  #: the sensor corrupts every Nth frame
    sensor_disconnect_after_s: float | None = None  #: the sensor's cable comes out (sim s)


class VirtualController:
    """A GRBL 1.1 (or Marlin) controller simulated on a pseudo-terminal.

    Parameters
    ----------
    dialect : "grbl" or "marlin"
    travel : ((x0, x1), (y0, y1), (z0, z1)), mm: the machine's own travel
    speedup : simulated seconds per real second (tests run motion fast)
    faults : Faults
    sensor : VirtualSensor or None
        A sensor stream on its own pseudo-terminal, sampled on the controller's
        simulated clock with the finger where the motion has it (``sensor.port``).
    """

    def __init__(
        self,
        dialect: str = "grbl",
        travel=((0, 200), (0, 200), (-20, 20)),
        speedup: float = 1.0,
        faults: Faults | None = None,
        sensor=None,
    ) -> None:
        if not (math.isfinite(speedup) and speedup > 0):
            raise ValueError(f"speedup={speedup!r} must be > 0 (simulated s per real s)")
        self.dialect = dialect
        self.sensor = sensor
        if sensor is not None:
            sensor.boot_s = 0.3 * float(speedup)
        self.sim_time = 0.0  #: simulated seconds since start
        self._closed = False
        self.travel = travel
        self.speedup = float(speedup)
        self.faults = faults or Faults()
        self.position = [0.0, 0.0, 0.0]
        self.state = "Idle"
        self.lines: list[str] = []  # every line received, in order
        self._segments: list[tuple[list[float], float]] = []  # (target, feed mm/min)
        self._busy_until = 0.0
        self._pending: str | None = None  # a reply held until motion and dwell finish
        self._feed = 0.0
        self._stop = threading.Event()
        self._buf = bytearray()
        self._expected_n = 0
        # A real board resets when its port is opened and prints its banner after booting;
        # the banner follows the client configuring the terminal (Pty.opened).
        self._pty = Pty()
        self.master, self._slave, self.port = self._pty.master, self._pty.slave, self._pty.port
        self._banner_at: float | None = None
        self._thread = threading.Thread(target=self._run, name="virtual-controller", daemon=True)

    # -- life -------------------------------------------------------------------------
    def start(self) -> VirtualController:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2)
        self._close_port()
        if self.sensor is not None:
            self.sensor.close()

    def _close_port(self) -> None:
        self._closed = True
        self._pty.close()

    def __enter__(self) -> VirtualController:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _banner(self) -> str:
        return "Grbl 1.1h ['$' for help]" if self.dialect == "grbl" else "start"

    # -- I/O --------------------------------------------------------------------------
    def _say(self, text: str) -> None:
        if self._closed:
            return
        try:
            os.write(self.master, (text + "\r\n").encode("ascii"))
        except OSError:
            self._close_port()

    def _reply(self, text: str) -> None:
        n = len(self.lines)
        f = self.faults
        if f.delay_s:
            time.sleep(f.delay_s)
        if f.drop_reply_every and n % f.drop_reply_every == 0:
            return
        if f.garble_reply_every and n % f.garble_reply_every == 0:
            text = text[::-1] + "#~"
        self._say(text)

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            self._step((now - last) * self.speedup)
            last = now
            if self._closed:  # the motion port is gone (a disconnect); the sensor goes on
                if self.sensor is None or self.sensor.closed:
                    return
                time.sleep(0.002)
                continue
            try:
                if self._pty.opened():
                    self._banner_at = now + 0.1
            except OSError:
                return
            if self._banner_at is not None and now >= self._banner_at:
                self._banner_at = None
                self._segments.clear()
                self._say(self._banner())
            if self._pending is not None and not self._segments and now >= self._busy_until:
                self._reply(self._pending)
                self._pending = None
            try:
                ready, _, _ = select.select([self.master], [], [], 0.002)
            except (OSError, ValueError):
                return
            if not ready:
                continue
            try:
                data = os.read(self.master, 1024)
            except OSError:
                return
            for b in data:
                self._byte(b)

    def _step(self, dt: float) -> None:
        """Advance the simulated clock by ``dt`` s; the sensor samples on the way."""
        s = self.sensor
        end = self.sim_time + dt
        if s is None:
            self._advance(dt)
            self.sim_time = end
            return
        s.poll_open(self.sim_time)
        s.tick(self.sim_time)
        times, where = [], []
        t = s.next_sample_time()
        while t is not None and t <= end:
            self._advance(t - self.sim_time)
            self.sim_time = max(self.sim_time, t)
            times.append(t)
            where.append(tuple(self.position))
            t += s.period()
        self._advance(end - self.sim_time)
        self.sim_time = end
        s.sample(times, where)
        s.tick(end)
        s.flush()

    def _byte(self, b: int) -> None:
        if self.dialect == "grbl" and b in (0x3F, 0x21, 0x7E, 0x18):  # ? ! ~ ^X
            self._realtime(b)
            return
        if b in (0x0A, 0x0D):
            if self._buf:
                line = self._buf.decode("ascii", "replace").strip()
                self._buf.clear()
                if line:
                    self._line(line)
            return
        self._buf.append(b)

    # -- realtime (GRBL) --------------------------------------------------------------
    def _realtime(self, b: int) -> None:
        if b == 0x3F:
            x, y, z = self.position
            self._say(f"<{self.state}|MPos:{x:.3f},{y:.3f},{z:.3f}|FS:{self._feed:.0f},0>")
        elif b == 0x21 and self.state == "Run":
            self.state = "Hold"
        elif b == 0x7E and self.state == "Hold":
            self.state = "Run" if self._segments else "Idle"
        elif b == 0x18:
            moving = bool(self._segments)
            self._segments.clear()
            self._pending = None
            self._say(self._banner())
            self.state = "Alarm" if moving or self.state == "Alarm" else "Idle"
            if moving:
                self._say("ALARM:3")

    # -- lines ------------------------------------------------------------------------
    def _line(self, line: str) -> None:
        self.lines.append(line)
        n = len(self.lines)
        f = self.faults
        if f.disconnect_after_lines and n >= f.disconnect_after_lines:
            self._close_port()
            return
        if f.alarm_after_lines and n == f.alarm_after_lines:
            self._segments.clear()
            self.state = "Alarm"
            self._say("ALARM:1")
            return
        if self.dialect == "marlin":
            self._marlin(line)
        else:
            self._grbl(line)

    def _grbl(self, line: str) -> None:
        up = line.upper().replace(" ", "")
        if up == "$X":
            if self.state == "Alarm":
                self.state = "Idle"
                self._say("[MSG:Caution: Unlocked]")
            self._reply("ok")
            return
        if up == "$H":
            self._segments.clear()
            self.position = [0.0, 0.0, 0.0]
            self.state = "Idle"
            self._busy_until = time.monotonic() + 0.2 / self.speedup
            self._pending = "ok"
            return
        if up.startswith("$"):
            self._reply("error:3")
            return
        if self.state == "Alarm":
            self._reply("error:9")
            return
        self._gcode(up, grbl=True)

    def _gcode(self, up: str, grbl: bool) -> None:
        words = _WORD.findall(up)
        if not words or "".join(f"{a}{b}" for a, b in words) != up.replace("+", ""):
            self._reply("error:2" if grbl else "Error:malformed line")
            return
        codes = [(a, float(b)) for a, b in words]
        g = [v for a, v in codes if a == "G"]
        axes = {a: v for a, v in codes if a in "XYZ"}
        fv = [v for a, v in codes if a == "F"]
        if fv:
            self._feed = fv[-1]
        if any(v not in (0, 1, 4, 21, 28, 90) for v in g) or any(
            a not in "GXYZFP" for a, _ in codes
        ):
            self._reply("error:20" if grbl else "Error:unknown command")
            return
        if 4 in g:  # dwell: the ok waits for motion to finish, then the dwell
            p = next((v for a, v in codes if a == "P"), 0.0)
            secs = p if grbl else p / 1000.0
            self._busy_until = max(time.monotonic(), self._finish_time()) + secs / self.speedup
            self._pending = "ok"
            return
        if 28 in g:
            self._segments.clear()
            self.position = [0.0, 0.0, 0.0]
            self._reply("ok")
            return
        if axes:
            if self._feed <= 0:
                self._reply("error:22" if grbl else "Error:no feed rate")
                return
            target = list(self._planned_end())
            for i, a in enumerate("XYZ"):
                if a in axes:
                    target[i] = axes[a]
            for i, (lo, hi) in enumerate(self.travel):
                if not lo <= target[i] <= hi:
                    self._segments.clear()
                    if grbl:
                        self.state = "Alarm"
                        self._say("ALARM:2")
                    else:
                        self._reply("Error:target outside the travel")
                    return
            self._segments.append((target, self._feed))
            if self.state == "Idle":
                self.state = "Run"
        self._reply("ok")

    def _marlin(self, line: str) -> None:
        m = re.fullmatch(r"N(\d+)\s+(.*)\*(\d+)", line)
        if m:
            body = line[: line.rindex("*")]
            n = int(m[1])
            if xor8(body) != int(m[3]):
                self._say("Error:checksum mismatch, Last Line: " + str(self._expected_n))
                self._say(f"Resend: {self._expected_n + 1}")
                self._reply("ok")
                return
            if m[2].startswith("M110"):
                self._expected_n = 0
                self._reply("ok")
                return
            self._expected_n = n
            line = m[2]
        up = line.upper().replace(" ", "")
        if up == "M400":
            self._busy_until = self._finish_time()
            self._pending = "ok"
            return
        if up == "M115":
            self._say("FIRMWARE_NAME:Marlin (virtual fingerdesign rig) PROTOCOL_VERSION:1.0")
            self._reply("ok")
            return
        if up == "M114":
            x, y, z = self.position
            self._say(f"X:{x:.2f} Y:{y:.2f} Z:{z:.2f} E:0.00 Count X:0 Y:0 Z:0")
            self._reply("ok")
            return
        if up.startswith("M"):
            self._reply("ok")
            return
        self._gcode(up, grbl=False)

    # -- motion -----------------------------------------------------------------------
    def _planned_end(self):
        return self._segments[-1][0] if self._segments else self.position

    def _finish_time(self) -> float:
        pos, t = self.position, 0.0
        for target, feed in self._segments:
            t += math.dist(pos, target) / (feed / 60.0)
            pos = target
        return time.monotonic() + t / self.speedup

    def _advance(self, dt: float) -> None:
        if self.state in ("Hold", "Alarm"):
            return
        while self._segments and dt > 0:
            target, feed = self._segments[0]
            d = math.dist(self.position, target)
            step = feed / 60.0 * dt
            if step >= d:
                self.position = list(target)
                self._segments.pop(0)
                dt -= d / (feed / 60.0)
            else:
                self.position = [
                    p + (q - p) * step / d for p, q in zip(self.position, target, strict=True)
                ]
                dt = 0
        if not self._segments and self.state == "Run":
            self.state = "Idle"
