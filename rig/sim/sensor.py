"""The virtual sensor: the sketch's framed stream on a pseudo-terminal, with physics.

The finger's strain comes from a *strain field* (``field(x, y, depth) -> strain`` per
strip, from strainmodel: :func:`fingerdesign.strain_field`), evaluated where the
virtual controller has the finger at each sample instant. Strain then goes the way it
goes on the bench:

strain -> dR/R (gauge factor, viscoelastic response, conditioning) -> R (baseline
with slow drift) -> divider voltage (with noise) -> 10-bit ADC counts -> framed line.

The viscoelastic response is the SI's Figure S14 shape: an immediate rise when a dot
strains the membrane, a gradual drop that settles above the baseline while the touch
lasts, and after release a residual that decays slowly. It is a two-state model: a
fast state ``m1`` follows the strain (``rise_s``), a slow state ``m2`` follows ``m1``
(``relax_s``), and dR/R = GF * ((1 - b) m1 + b m2 + a max(m1 - m2, 0)). A step of
strain e gives (1 + a - b) e at once, settling to e; on release b e remains, decaying
with ``relax_s``.

The sensor's longer history, each a named parameter (0 turns it off):

* streaking (S22b, S22d): a residue ``m3`` that builds while the membrane is strained,
  the faster the deeper (its rate ``streak`` * GF e * e / ``streak_strain`` per second,
  so a touch at twice the strain leaves four times the residue, twice as much of its
  own signal), and decays over ``streak_s``: it carries over to the next touches, and
  touches close in time add up;
* conditioning over repetitions (S15-S17): the gain falls by up to ``mullins`` as the
  membrane is worked (its exposure, the integral of strain over time, against
  ``mullins_exposure``): a large drop over the first touches, little after (the
  Mullins effect of filled rubbers); and by up to ``conditioning`` over the test's
  time (``conditioning_s``);
* the baseline's drift (``drift_per_hour``) and a supply that gets noisier the longer
  it is on (``supply_noise_per_hour``, S15's "noisy when left on").

The membrane's history survives a reboot of the sketch (a port's open resets the
Arduino, not the latex).
"""

from __future__ import annotations

import contextlib
import math
import os
import termios
from dataclasses import dataclass

import numpy as np

from .._errors import PlanError
from .._pty import Pty
from ..sensor._stream import encode_frames, encode_header

__all__ = ["SensorModel", "VirtualSensor"]

BOOT_S = 0.3  #: the sketch's bootloader wait after an open, s, before its header
LINK_BYTES = 1 << 16  #: what a USB serial link buffers for a reader, bytes
_NOLOCK = contextlib.nullcontext()


def first_order(b: float, c: float, x: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """y[n] = b * x[n] + c * y[n - 1] down the rows of ``x``, from y[-1] = ``y0``.

    The sensor's first-order lags, as ``scipy.signal.lfilter([b], [1, -c], x, axis=0,
    zi=c * y0)`` computes them and in its order, so the same doubles however the samples
    come in batches, and a sample that is not finite spoils only what follows it (the
    tests compare the two). A loop over the rows, in Python: the sensor's batches are a
    few hundred samples of a few strips (as fast as lfilter there), and importing
    scipy.signal costs about 1.5 s of every process that runs the virtual rig.
    """
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return x.copy()
    columns = x.reshape(len(x), -1).T.tolist()
    starts = np.broadcast_to(np.asarray(y0, dtype=float), x.shape[1:]).ravel().tolist()
    out = []
    for col, acc in zip(columns, starts, strict=True):
        ys = []
        for v in col:
            acc = b * v + c * acc
            ys.append(acc)
        out.append(ys)
    return np.array(out).T.reshape(x.shape)


@dataclass(frozen=True)
class SensorModel:
    """The bench the virtual sensor simulates (defaults: the SI's strips and divider).

    Parameters
    ----------
    rate_hz : int, Hz
        Samples per second (simulated time), as the sketch; 1..5000.
    gauge_factor : float or tuple of float
        dR/R per strain (SI: 14), or one per strip.
    r0 : tuple of float, kOhm
        Unstrained resistance per strip (as many strips as values).
    r_ref : float, kOhm
        The divider's fixed resistor.
    v_supply : float, V
        Also the ADC's reference.
    noise_v : float, V
        Voltage noise (1 sigma).
    rise_s : float, s
        Fast time constant (``m1`` follows the strain).
    relax_s : float, s
        Slow time constant (``m2`` follows ``m1``).
    overshoot : float
        a: the immediate rise above the settled value, fraction.
    residual : float
        b: what remains at release, fraction.
    drift_per_hour : float, per hour
        Slow baseline drift of R0, fraction.
    conditioning : float
        The gain lost as the test goes on (SI S16), fraction.
    conditioning_s : float, s
        Its time constant.
    streak : float, per s
        The streaking residue's growth per second of strain, at ``streak_strain``, as a
        fraction of GF x strain (SI S22b: "not returning to the baseline for quite some
        time"); it grows with the strain squared (S22d: less at smaller deflections).
    streak_strain : float, strain
        The strain ``streak`` is given at.
    streak_s : float, s
        The residue's decay (several of the SI's 14 s touches).
    mullins : float
        The gain lost as the membrane is first worked (SI S17), fraction.
    mullins_exposure : float, strain s
        The exposure (strain x s) over which it goes.
    supply_noise_per_hour : float, V per hour
        Noise added per hour the supply is on (1 sigma).
    seed : int
        Seeds the noise's random generator.

    Examples
    --------
    >>> import rig
    >>> m = rig.SensorModel()
    >>> m.rate_hz, m.gauge_factor, round(m.peak_gain, 2)  # a quick touch peaks 1.2 x GF x strain
    (500, 14.0, 1.2)
    """

    rate_hz: int = 500  #: samples per second (simulated time), as the sketch
    gauge_factor: float | tuple[float, ...] = 14.0  #: dR/R per strain (SI: 14), or per strip
    r0: tuple[float, ...] = (28.0, 30.0, 32.0)  #: unstrained resistance per strip, kOhm
    r_ref: float = 30.0  #: the divider's fixed resistor, kOhm
    v_supply: float = 5.0  #: V (also the ADC's reference)
    noise_v: float = 0.002  #: voltage noise (1 sigma), V
    rise_s: float = 0.01  #: fast time constant, s
    relax_s: float = 0.4  #: slow time constant, s
    overshoot: float = 0.35  #: a: the immediate rise above the settled value, fraction
    residual: float = 0.15  #: b: what remains at release, fraction
    drift_per_hour: float = 0.01  #: slow baseline drift of R0, fraction per hour
    conditioning: float = 0.1  #: the gain lost as the test goes on (SI S16), fraction
    conditioning_s: float = 1800.0  #: its time constant, s
    #: the streaking residue's growth per second of strain, at ``streak_strain``, as a
    #: fraction of GF x strain (SI S22b: "not returning to the baseline for quite some
    #: time"); it grows with the strain squared (S22d: less at smaller deflections)
    streak: float = 0.1
    streak_strain: float = 0.05  #: the strain ``streak`` is given at
    streak_s: float = 20.0  #: the residue's decay, s (several of the SI's 14 s touches)
    mullins: float = 0.1  #: the gain lost as the membrane is first worked (SI S17), fraction
    mullins_exposure: float = 0.03  #: the exposure (strain x s) over which it goes, strain s
    supply_noise_per_hour: float = 0.002  #: noise added per hour the supply is on, V (1 sigma)
    seed: int = 0

    @property
    def peak_gain(self) -> float:
        """A quick touch's peak dR/R per GF * strain.

        The rise's overshoot over what remains, 1 + overshoot - residual (the processing
        takes each touch's peak).
        """
        return 1.0 + self.overshoot - self.residual

    def without_history(self) -> SensorModel:
        """The same bench with a sensor that forgets at once (an ideal elastic strip).

        No overshoot, residual, streaking or conditioning; noise and drift as they are.

        Returns
        -------
        SensorModel

        Examples
        --------
        >>> import rig
        >>> m = rig.SensorModel().without_history()
        >>> m.peak_gain, m.streak, m.mullins
        (1.0, 0.0, 0.0)
        """
        import dataclasses

        return dataclasses.replace(
            self, overshoot=0.0, residual=0.0, conditioning=0.0, streak=0.0, mullins=0.0
        )

    def __post_init__(self) -> None:
        """Check the model's values, naming the bad one."""
        if not (isinstance(self.rate_hz, int) and 1 <= self.rate_hz <= 5000):
            raise PlanError(f"rate_hz={self.rate_hz!r} Hz must be a whole number in 1..5000")
        gf = self.gauge_factor if isinstance(self.gauge_factor, tuple) else (self.gauge_factor,)
        if not gf or not all(isinstance(g, int | float) and math.isfinite(g) and g > 0 for g in gf):
            raise PlanError(f"gauge_factor={self.gauge_factor!r} must be > 0 (or one per strip)")
        if isinstance(self.gauge_factor, tuple) and len(gf) != len(self.r0):
            raise PlanError(f"gauge_factor has {len(gf)} values for {len(self.r0)} strips (r0)")
        units = {"rise_s": "s", "relax_s": "s", "conditioning_s": "s", "streak_s": "s"}
        units |= {"r_ref": "kOhm", "v_supply": "V", "streak_strain": "strain"}
        units |= {"mullins_exposure": "strain s"}
        for name, unit in units.items():
            v = getattr(self, name)
            if not (_number(v) and v > 0):
                raise PlanError(f"{name}={v!r} {unit} must be finite and > 0")
        fractions = ("overshoot", "residual", "conditioning", "mullins")
        for name in fractions:
            v = getattr(self, name)
            if not (_number(v) and 0 <= v < 1):
                raise PlanError(f"{name}={v!r} must be a fraction in 0..1 (1 excluded)")
        for name, unit in (("streak", "per s"), ("supply_noise_per_hour", "V"), ("noise_v", "V")):
            v = getattr(self, name)
            if not (_number(v) and 0 <= v <= 10):
                raise PlanError(f"{name}={v!r} {unit} must be a number in 0..10")
        if not (_number(self.drift_per_hour) and abs(self.drift_per_hour) <= 1):
            raise PlanError(
                f"drift_per_hour={self.drift_per_hour!r} must be a fraction in -1..1 per hour"
            )
        if self.streak_strain < 1e-6:
            raise PlanError(f"streak_strain={self.streak_strain!r} strain must be at least 1e-6")
        if not all(math.isfinite(r) and r > 0 for r in self.r0):
            raise PlanError(f"r0={self.r0!r} kOhm must all be > 0")


def _number(v) -> bool:
    """A finite real number (numpy's too), not a bool."""
    ok = isinstance(v, int | float | np.integer | np.floating) and not isinstance(
        v, bool | np.bool_
    )
    return ok and math.isfinite(v)


class VirtualSensor:
    r"""The sketch on a pseudo-terminal: a header on (re)open, then one frame per sample.

    Driven by :class:`VirtualController`, which calls :meth:`sample` with the finger's
    position at each sample instant (simulated time), so motion and samples share one
    clock.

    Parameters
    ----------
    field : callable or None
        ``field(x, y, depth)`` takes arrays (mm; depth below first contact) and returns
        strain of shape (n, strips). None: one still being computed: the sketch sends its
        header (and streams) only once ``.field`` is set.
    model : SensorModel, optional
        Default ``SensorModel()``.
    z_contact : float, mm
        The z of first contact (the bench's frame, as the controller moves the axes).
    faults : Faults, optional
        Its own: the frame and sensor faults (``drop_frame_every``,
        ``garble_frame_every``, ``sensor_reboot_after_s``, ``sensor_disconnect_after_s``);
        the controller's do not reach it.
    link_bytes : int, bytes
        What the link holds for a reader that lags (256..2**30; a USB serial link's
        buffers): in real time a reader that lags longer loses whole frames; on
        simulated time the rig waits for it.

    Examples
    --------
    >>> import numpy as np, rig, serial
    >>> field = lambda x, y, depth: np.zeros((len(x), 3))
    >>> with rig.VirtualController(speedup=10, sensor=rig.VirtualSensor(field)) as board:
    ...     port = serial.Serial(board.sensor.port, 500000, timeout=1)
    ...     header = port.readline()
    ...     port.close()
    >>> header
    b'#fingersensor 1 rate_hz=500 strips=3 timescale=10\r\n'
    """

    def __init__(
        self,
        field,
        model: SensorModel | None = None,
        z_contact: float = 0.0,
        faults=None,
        link_bytes: int = LINK_BYTES,
    ) -> None:
        if not (isinstance(link_bytes, int) and 256 <= link_bytes <= 1 << 30):
            raise PlanError(f"link_bytes={link_bytes!r} must be a whole number in 256..2**30 bytes")
        self.field = field
        self.model = model or SensorModel()
        self.strips = len(self.model.r0)
        self.z_contact = float(z_contact)
        self.faults = faults
        self._pty = Pty()
        self.master, self._slave, self.port = self._pty.master, self._pty.slave, self._pty.port
        os.set_blocking(self.master, False)
        self._rng = np.random.default_rng(self.model.seed)
        # the membrane's state (its history outlives the sketch's reboots)
        self._m1 = np.zeros(self.strips)  # the fast state
        self._m2 = np.zeros(self.strips)  # the slow one
        self._m3 = np.zeros(self.strips)  # the streaking residue (dR/R)
        self._worked = np.zeros(self.strips)  # the exposure so far, strain s
        self._last: float | None = None  # the last sample's time, s
        self._pending = bytearray()
        #: bytes the link holds for a reader that lags (a USB serial link's buffers, some
        #: 4 s of the stream at 500 Hz): in real time a reader that lags longer loses whole
        #: frames; on simulated time the rig waits for it
        self.link_bytes = int(link_bytes)
        self.protocol = 1  #: the version its header announces
        self.speedup = 1.0  #: the rig's speed-up where it runs in real time
        self.clock = None  #: the rig's clock (:class:`rig.sim.SimClock`), once on a rig
        self._paced = False  #: this boot is on simulated time (its header says from when)
        self._rebooted = False
        self.closed = False
        self.frames_sent = 0
        self._boot(None)

    def use_clock(self, clock, speedup: float = 1.0) -> None:
        """Run on ``clock`` (the controller's), whose real-time pace is ``speedup``.

        Parameters
        ----------
        clock : SimClock
            Its port is added to it.
        speedup : float
            Simulated s per real s, where the rig runs in real time.
        """
        self.clock = clock
        self.speedup = float(speedup)
        clock.add_port(self.port, self._on_attach)

    def _on_attach(self) -> None:
        """A host is about to open the port: what waits in it from before is dropped."""
        if self.closed:
            return
        try:
            termios.tcflush(self._slave, termios.TCIFLUSH)
        except termios.error:
            pass
        self._pending.clear()

    # -- the board's life -------------------------------------------------------------
    def _boot(self, t: float | None) -> None:
        """Reset (an open of the port resets the Arduino): seq and micros() restart.

        The header follows at simulated time ``t`` (None: not until the port is opened).
        """
        self.booted_at: float | None = None  # simulated time of the header; None: not running
        self.seq = 0  # (what the link holds from before goes on: it is made, counted)
        self._header_due = t

    def poll_open(self, t: float, paced: bool = False) -> bool:
        """A client configuring the terminal is an open: reboot, the header to follow.

        Parameters
        ----------
        t : float, s
            Simulated time now.
        paced : bool
            The rig waits for its host: the bootloader's wait (0.3 s) is of simulated
            time; otherwise of real time.

        Returns
        -------
        bool
            True if the port was opened.
        """
        if self.closed:
            return False
        try:
            if not self._pty.opened():
                return False
        except OSError:
            return False
        self._paced = bool(paced)
        self._boot(t + BOOT_S * (1.0 if paced else self.speedup))
        return True

    def period(self) -> float:
        """Seconds between samples.

        Returns
        -------
        float, s
        """
        return 1.0 / self.model.rate_hz

    def next_sample_time(self) -> float | None:
        """Simulated time of the next sample, or None while the board is not running.

        Returns
        -------
        float or None, s
        """
        if self.closed or self.booted_at is None or self._header_due is not None:
            return None
        return self.booted_at + self.seq * self.period()

    def next_event(self) -> float:
        """Simulated time of its next event: the header, a fault's moment (inf: none).

        Returns
        -------
        float, s
        """
        out = [math.inf]
        if self._header_due is not None:
            out.append(self._header_due)
        f = self.faults
        if self.booted_at is not None and f is not None:
            if f.sensor_reboot_after_s is not None and not self._rebooted:
                out.append(self.booted_at + f.sensor_reboot_after_s)
            if f.sensor_disconnect_after_s is not None:
                out.append(self.booted_at + f.sensor_disconnect_after_s)
        return min(out)

    def pending(self) -> int:
        """Bytes made that the port has not taken yet.

        Returns
        -------
        int
            0 once the port is closed.
        """
        return 0 if self._pty.closed else len(self._pending)

    def backlogged(self) -> bool:
        """Whether its recorder is as far behind as the link holds (the rig must wait).

        Returns
        -------
        bool
            True only on simulated time, for a recorder (:meth:`SimClock.stream`).
        """
        if self.closed or not self._paced or self.clock is None:
            return False
        if self.clock.reader(self.port) != "stream":
            return False
        return self.clock.backlog(self.port) >= self.link_bytes

    def tick(self, t: float) -> None:
        """Advance to simulated time ``t``: the header after a boot, faults due.

        Parameters
        ----------
        t : float, s
        """
        due = self._header_due
        if due is not None and t >= due - 1e-12 and not self.closed and self.field is not None:
            self.booted_at, self._header_due = max(due, t), None  # (later: a field came late)
            m = self.model
            if self._paced:
                epoch = round(self.booted_at * 1e6)
                self._write(encode_header(self.protocol, m.rate_hz, self.strips, epoch_us=epoch))
            else:
                self._write(encode_header(self.protocol, m.rate_hz, self.strips, self.speedup))
        f = self.faults
        reboot = getattr(f, "sensor_reboot_after_s", None)
        if (
            reboot is not None
            and not self._rebooted
            and self.booted_at is not None
            and t - self.booted_at >= reboot - 1e-12
        ):
            self._rebooted = True  # a brown-out: micros() and seq restart, a new header
            self._boot(t + 0.01)
        if (
            f is not None
            and f.sensor_disconnect_after_s is not None
            and self.booted_at is not None
            and t - self.booted_at >= f.sensor_disconnect_after_s - 1e-12
        ):
            self.unplug()

    # -- physics ------------------------------------------------------------------------
    def sample(self, times, positions) -> None:
        """Emit the frames for samples at ``times`` (s) with the finger at ``positions``.

        Parameters
        ----------
        times : array of float, s
            Simulated, one per sample, in order.
        positions : array (n, 3), mm
            Where the axes are then, in the bench's frame.
        """
        if self.closed or not len(times):
            return
        m = self.model
        t = np.asarray(times, dtype=float)
        p = np.asarray(positions, dtype=float).reshape(-1, 3)
        depth = self.z_contact - p[:, 2]
        strain = np.asarray(self.field(p[:, 0], p[:, 1], depth), dtype=float).reshape(
            len(t), self.strips
        )
        dt = self.period()
        if self._last is not None and t[0] - self._last > 1.5 * dt:
            # no samples between (the sketch rebooting): the states relax as if the strip
            # were at rest, over the time that passed
            gap = t[0] - self._last - dt
            self._m1 = self._m1 * math.exp(-gap / m.rise_s)
            self._m2 = self._m2 * math.exp(-gap / m.relax_s)
            self._m3 = self._m3 * math.exp(-gap / m.streak_s)
        self._last = float(t[-1])
        gain = 1.0 - m.conditioning * (1.0 - np.exp(-t / m.conditioning_s))
        # the exposure before each sample: the membrane worked so far
        worked = self._worked + dt * np.cumsum(np.maximum(strain, 0.0), axis=0)
        before = np.vstack([self._worked[None, :], worked[:-1]])
        self._worked = worked[-1].copy()
        gain = gain[:, None] * (1.0 - m.mullins * (1.0 - np.exp(-before / m.mullins_exposure)))
        e = np.asarray(m.gauge_factor, dtype=float) * strain * gain
        a1 = 1.0 - math.exp(-dt / m.rise_s)
        a2 = 1.0 - math.exp(-dt / m.relax_s)
        m1 = first_order(a1, 1.0 - a1, e, self._m1)
        m2 = first_order(a2, 1.0 - a2, m1, self._m2)
        # the residue: a leaky integral of its rate (exact for a rate held over a sample)
        decay = math.exp(-dt / m.streak_s)
        rate = m.streak * e * np.maximum(strain, 0.0) / m.streak_strain
        k3 = m.streak_s * (1.0 - decay)
        m3 = first_order(k3, decay, rate, self._m3)
        self._m1, self._m2, self._m3 = m1[-1].copy(), m2[-1].copy(), m3[-1].copy()
        b, a = m.residual, m.overshoot
        dr = (1 - b) * m1 + b * m2 + a * np.maximum(m1 - m2, 0.0) + m3
        r0 = np.asarray(m.r0) * (1.0 + m.drift_per_hour * t / 3600.0)[:, None]
        r = r0 * (1.0 + dr)
        noise = (m.noise_v + m.supply_noise_per_hour * t / 3600.0)[:, None]
        v = m.v_supply * r / (r + m.r_ref) + noise * self._rng.standard_normal(r.shape)
        v = np.nan_to_num(v, nan=m.v_supply, posinf=m.v_supply, neginf=0.0)  # (the rails)
        counts = np.clip(np.rint(v / m.v_supply * 1023), 0, 1023).astype(int)
        t_us = np.rint((t - self.booted_at) * 1e6).astype(np.int64) % (1 << 32)  # micros()
        seqs = range(self.seq, self.seq + len(t))
        self.seq += len(t)
        out = encode_frames(seqs, t_us, counts)
        f = self.faults
        if f is not None and (f.drop_frame_every or f.garble_frame_every):
            kept = []
            for n, line in zip(range(seqs.start + 1, seqs.stop + 1), out, strict=True):
                if f.drop_frame_every and n % f.drop_frame_every == 0:
                    continue
                if f.garble_frame_every and n % f.garble_frame_every == 0:
                    line = line[:5] + "#" + line[6:]
                kept.append(line)
            out = kept
        self.frames_sent += len(out)
        self._write("".join(out))

    def _write(self, text: str) -> None:
        data = text.encode("ascii")
        clock = self.clock
        with _NOLOCK if clock is None else clock.lock:
            # Who reads decides what a reader that falls behind costs: a recorder on the
            # rig's simulated time is waited for (the rig runs no further than the link
            # holds); a host reading on that time now and then (a probe) loses whole
            # frames past the link's size, counted as it reads; in real time the link
            # loses them as a real USB serial link does (the host sees the gap in seq).
            reader = clock.reader(self.port) if clock is not None and self._paced else None
            if reader == "host":
                if clock.backlog(self.port) + len(data) > self.link_bytes:
                    return
            elif reader is None:
                link = self.link_bytes * max(1.0, self.speedup)  # a bench's real seconds
                if len(self._pending) + len(data) > link:
                    return
            self._pending.extend(data)
            if clock is not None:
                clock.made(self.port, len(data))
        self.flush()

    def flush(self) -> None:
        """Write what the link holds to the pseudo-terminal, as much as it takes."""
        if self._pty.closed:
            return
        if self._pending:
            try:
                if self.clock is None:
                    n = os.write(self.master, self._pending)
                else:
                    with self.clock.lock:
                        n = self.clock.put(self.port, self.master, bytes(self._pending))
                del self._pending[:n]
            except BlockingIOError:
                pass
            except OSError:
                self.close()
                return
        if self.closed and self._drained():
            self._pty.close()  # unplugged: once its reader has what the link held

    def _drained(self) -> bool:
        """Whether its reader has read everything made (or nobody on the clock waits)."""
        if self._pending:
            return False
        clock = self.clock
        return clock is None or clock.reader(self.port) is None or clock.backlog(self.port) <= 0

    def unplug(self) -> None:
        """The cable comes out: no more frames.

        In real time what the link held is lost with it; on the rig's simulated time its
        reader first gets what the link held (the same on any machine), then the port is
        gone.
        """
        if self.closed:
            return
        self.closed = True
        if self.clock is not None:
            self.clock.gone(self.port)
        if not self._paced or self._drained():
            self._pty.close()

    def close(self) -> None:
        """The sensor is gone at once: its pseudo-terminal is closed."""
        if not self.closed:
            self.closed = True
            if self.clock is not None:
                self.clock.gone(self.port)
        self._pty.close()
