"""The sensor stream: frames from the Arduino sketch, and DAQ files as the SI recorded them.

The sketch (``rig/firmware/fingersensor``, installed with the package) sends one line
per sample (:func:`encode_frames` writes them as it does, for the virtual sensor),
``$<seq>,<t_us>,<adc0>,...*<XX>`` with XX the XOR of the bytes between '$' and '*',
after a header ``#fingersensor 1 rate_hz=<R> strips=<N>`` (a simulated board adds
`` timescale=<S>`` where it runs in real time S times as fast, or `` epoch_us=<E>`` where it
runs on a simulated clock shared with its host: its micros() read 0 at that clock's E us).
:class:`FrameParser`
turns bytes (in any chunks) into frames and counts what went wrong: corrupted
frames (bad checksum or shape), dropped ones (gaps in seq) and out-of-order ones.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._errors import RigError
from .._framing import xor8

__all__ = [
    "DAQError",
    "Frame",
    "FrameParser",
    "encode_frames",
    "encode_header",
    "iter_daq",
    "read_daq",
]

PROTOCOL = 1  #: the sensor protocol version this parser reads (the header's first number)
_RECORD = re.compile(rb"(?=[$#])")  #: where a record starts inside a line
#: a well-formed frame's line: $<digits>,<digits>,...*<two hex digits>
_FAST = re.compile(rb"\$([0-9]+(?:,[0-9]+)+)\*([0-9A-Fa-f]{2})\r?")
_HEADER = re.compile(
    r"#fingersensor (\d+) rate_hz=(\d+) strips=(\d+)"
    r"(?: timescale=(\d+(?:\.\d+)?))?(?: epoch_us=(\d+))?"
)
_SEQ_MOD = 1 << 32


@dataclass(frozen=True)
class Frame:
    r"""One sample from the sketch: its seq, its time (micros()), its counts, its boot.

    Parameters
    ----------
    seq : int
        Sample number since boot.
    t_us : int, us
        Sample time on the board (its micros()), since boot.
    adc : tuple of int
        One 10-bit reading per strip.
    boot : int
        Which header (boot of the board) it follows: 0 before any.

    Examples
    --------
    >>> import rig
    >>> line = rig.encode_frames([1], [2000], [[500, 510, 520]])[0]
    >>> line
    '$1,2000,500,510,520*05\r\n'
    >>> rig.FrameParser().feed(line.encode())
    [Frame(seq=1, t_us=2000, adc=(500, 510, 520), boot=0)]
    """

    seq: int  #: sample number since boot
    t_us: int  #: sample time on the board, microseconds since boot
    adc: tuple[int, ...]  #: one 10-bit reading per strip
    boot: int = 0  #: which header (boot of the board) it follows: 0 before any


def encode_header(
    version: int,
    rate_hz: int,
    strips: int,
    timescale: float | None = None,
    epoch_us: int | None = None,
) -> str:
    r"""The line the sketch sends on every boot.

    Parameters
    ----------
    version : int
        The protocol's version (:data:`PROTOCOL`).
    rate_hz : int
        Samples per second of the board's clock.
    strips : int
        ADC counts per frame.
    timescale : float, optional
        How many of the board's microseconds pass per real one: a simulated board that
        runs faster says so; the sketch on hardware does not.
    epoch_us : int, optional
        A simulated board on a clock it shares with its host: that clock's time (us) at
        which the board's micros() read 0, so that its samples and the host's events
        share one time line exactly.

    Returns
    -------
    str
        The line, CR LF ended.

    Examples
    --------
    >>> import rig
    >>> rig.encode_header(1, 500, 3)
    '#fingersensor 1 rate_hz=500 strips=3\r\n'
    >>> p = rig.FrameParser()
    >>> _ = p.feed(rig.encode_header(1, 500, 3, timescale=50).encode())
    >>> p.version, p.rate_hz, p.strips, p.timescale
    (1, 500, 3, 50.0)
    >>> _ = p.feed(rig.encode_header(1, 500, 3, epoch_us=300000).encode())
    >>> p.timescale, p.epoch_us
    (None, 300000)
    """
    tail = f" timescale={float(timescale):g}" if timescale is not None else ""
    tail += f" epoch_us={int(epoch_us)}" if epoch_us is not None else ""
    return f"#fingersensor {int(version)} rate_hz={int(rate_hz)} strips={int(strips)}{tail}\r\n"


def encode_frames(seqs, t_us, counts) -> list[str]:
    r"""The sketch's lines for samples numbered ``seqs``.

    ``$seq,t_us,c0,...*XX``, XX the XOR of the bytes between ``$`` and ``*`` (all computed
    at once). The encoder :class:`FrameParser` decodes.

    Parameters
    ----------
    seqs : sequence of int, length n
        The samples' numbers.
    t_us : array_like of int, shape (n,), us
        When each was taken (the board's micros()).
    counts : array_like of int, shape (n, strips)
        ADC counts.

    Returns
    -------
    list of str
        One line per sample, CR LF ended.

    Examples
    --------
    >>> import numpy as np, rig
    >>> rig.encode_frames([7], [14000], np.array([[1, 2, 3]]))
    ['$7,14000,1,2,3*32\r\n']
    """
    bodies = [
        f"{q},{u}," + ",".join(map(str, c))
        for q, u, c in zip(
            list(seqs), np.asarray(t_us).tolist(), np.asarray(counts).tolist(), strict=True
        )
    ]
    if not bodies:
        return []
    lengths = np.fromiter(map(len, bodies), dtype=np.int64, count=len(bodies))
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    joined = np.frombuffer("".join(bodies).encode("ascii"), dtype=np.uint8)
    checks = np.bitwise_xor.reduceat(joined, starts).tolist()
    return [f"${b}*{c:02X}\r\n" for b, c in zip(bodies, checks, strict=True)]


class FrameParser:
    """Bytes in, frames out; ``stats`` says what was dropped, corrupted or reordered.

    :meth:`records` gives the frames as arrays (the recorder's path: a block of
    well-formed lines is checked and converted with numpy, not line by line, so a
    500 Hz stream sped up 50 times costs the host little); :meth:`feed` as
    :class:`Frame` objects. Both keep the same state and counts.

    Parameters
    ----------
    strips : int, optional
        Counts per frame; None: the first header says (before it, the first frame's
        width).

    Examples
    --------
    >>> import numpy as np, rig
    >>> lines = rig.encode_frames([0, 1, 3], [0, 2000, 6000], np.full((3, 3), 500))
    >>> p = rig.FrameParser()
    >>> frames = p.feed((rig.encode_header(1, 500, 3) + "".join(lines)).encode())
    >>> [f.seq for f in frames], p.rate_hz, p.stats["dropped"]
    ([0, 1, 3], 500, 1)
    """

    def __init__(self, strips: int | None = None) -> None:
        self.strips = strips
        self.rate_hz: int | None = None
        self.version: int | None = None  #: the header's protocol version
        self.headers = 0  #: headers seen: each one a boot of the board
        #: the board's microseconds per real one, where its header says (a simulated
        #: board's speed-up; hardware's header does not: its clock is the real one)
        self.timescale: float | None = None
        #: a simulated board's micros() zero on the clock its host shares, us (else None)
        self.epoch_us: int | None = None
        self._buf = bytearray()
        self._last: int | None = None
        self.stats = {"frames": 0, "corrupted": 0, "dropped": 0, "out_of_order": 0}

    def feed(self, data: bytes) -> list[Frame]:
        """The complete frames in what has come so far, as :class:`Frame` objects.

        Parameters
        ----------
        data : bytes
            What came since the last call, in any chunk (a torn line waits for the rest).

        Returns
        -------
        list of Frame
            The good ones, in order; headers, damaged and reordered lines are counted in
            ``stats``, not returned.
        """
        block = self._take(data)
        if block is None:
            return []
        fast = self._block(block)
        if fast is None:
            return self._frames(block)
        seq, t, adc, boot = fast
        return [
            Frame(int(q), int(u), tuple(int(v) for v in a), int(b))
            for q, u, a, b in zip(seq, t, adc, boot, strict=True)
        ]

    def records(self, data: bytes):
        """The complete frames in what has come so far.

        Before a header has said how many strips there are, frames of another width than
        the first are corrupted.

        Parameters
        ----------
        data : bytes
            What came since the last call, in any chunk (a torn line waits for the rest).

        Returns
        -------
        seq : ndarray of int64, shape (n,)
        t_us : ndarray of int64, shape (n,), us
        adc : ndarray of int64, shape (n, strips)
        boot : ndarray of int64, shape (n,)
        """
        block = self._take(data)
        if block is None:
            return self._empty()
        fast = self._block(block)
        if fast is not None:
            return fast
        frames = self._frames(block)
        if not frames:
            return self._empty()
        n = self.strips or len(frames[0].adc)
        keep = [f for f in frames if len(f.adc) == n]
        self.stats["corrupted"] += len(frames) - len(keep)
        self.stats["frames"] -= len(frames) - len(keep)
        return (
            np.array([f.seq for f in keep], dtype=np.int64),
            np.array([f.t_us for f in keep], dtype=np.int64),
            np.array([f.adc for f in keep], dtype=np.int64).reshape(len(keep), n),
            np.array([f.boot for f in keep], dtype=np.int64),
        )

    def _take(self, data: bytes) -> bytes | None:
        """The complete lines received so far (the rest waits for its newline)."""
        self._buf.extend(data)
        end = self._buf.rfind(b"\n")
        if end < 0:
            return None
        block = bytes(self._buf[: end + 1])
        del self._buf[: end + 1]
        return block

    def _frames(self, block: bytes) -> list[Frame]:
        """Line by line: headers, torn lines, damage, gaps going back."""
        frames = []
        for line in block.split(b"\n")[:-1]:
            # a line torn by a reset (the board lost the rest of it) runs into the next
            # one: every "$" or "#" starts a record, and what comes before it is torn
            for piece in _RECORD.split(line.strip(b"\r ")):
                if piece:
                    f = self._line(piece)
                    if f is not None:
                        frames.append(f)
        return frames

    def _empty(self):
        z = np.zeros(0, dtype=np.int64)
        return z, z, np.zeros((0, self.strips or 0), dtype=np.int64), z

    def _block(self, block: bytes):
        """A block of lines that are all well-formed frames in order.

        Converted at once; None if any line is not (a header, damage, a gap going back):
        then line by line.
        """
        if self.strips is None or b"#" in block:
            return None
        lines = block.split(b"\n")[:-1]
        m = [_FAST.fullmatch(line) for line in lines]
        if not m or not all(m):
            return None
        bodies = [x[1] for x in m]
        cat = b"".join(bodies)
        lengths = np.fromiter(map(len, bodies), dtype=np.int64, count=len(bodies))
        starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
        check = np.bitwise_xor.reduceat(np.frombuffer(cat, dtype=np.uint8), starts)
        sent = np.frombuffer(bytes.fromhex(b"".join(x[2] for x in m).decode()), dtype=np.uint8)
        width = 2 + self.strips
        if (check != sent).any() or any(b.count(b",") != width - 1 for b in bodies):
            return None
        v = np.array(b",".join(bodies).split(b","), dtype=np.int64).reshape(-1, width)
        seq = v[:, 0]
        prev = np.concatenate(([seq[0] - 1 if self._last is None else self._last], seq[:-1]))
        step = (seq - prev) % _SEQ_MOD
        if ((step == 0) | (step > _SEQ_MOD // 2)).any():
            return None
        self.stats["dropped"] += int((step - 1).sum())
        self.stats["frames"] += len(seq)
        self._last = int(seq[-1])
        return seq, v[:, 1], v[:, 2:], np.full(len(seq), self.headers, dtype=np.int64)

    def _line(self, raw: bytes) -> Frame | None:
        text = raw.decode("ascii", "replace")
        if text.startswith("#"):
            m = _HEADER.match(text)
            if m:
                self.headers += 1
                self.version = int(m[1])
                self.rate_hz = int(m[2])
                self.strips = int(m[3])
                self.timescale = float(m[4]) if m[4] else None
                self.epoch_us = int(m[5]) if m[5] else None
                self._last = None  # the board (re)booted: seq starts again
            return None
        if not (text.startswith("$") and len(text) > 4 and text[-3] == "*"):
            self.stats["corrupted"] += 1
            return None
        body = text[1:-3]
        try:
            ok = int(text[-2:], 16) == xor8(body)
            fields = [int(v) for v in body.split(",")]
        except ValueError:
            ok = False
        if not ok or len(fields) < 3 or (self.strips and len(fields) != 2 + self.strips):
            self.stats["corrupted"] += 1
            return None
        seq, t, *adc = fields
        if self._last is not None:
            step = (seq - self._last) % _SEQ_MOD
            if step == 0 or step > _SEQ_MOD // 2:
                self.stats["out_of_order"] += 1
                return None
            self.stats["dropped"] += step - 1
        self._last = seq
        self.stats["frames"] += 1
        return Frame(seq, t, tuple(adc), self.headers)


class DAQError(RigError, ValueError):
    """A DAQ file that is not in the expected layout (names the file and line)."""


def iter_daq(path, chunk_rows: int = 200_000):
    r"""Read a DAQ file in chunks: (time s, volts of shape (rows, strips)) per chunk.

    The SI's layout: CSV, a time column then one voltage column per strip; a header
    row is skipped. A file that is not text is a DAQError naming it.

    Parameters
    ----------
    path : str or path-like
    chunk_rows : int
        About how many rows a chunk holds (blocks of at most 1 MB): memory stays bounded
        by it.

    Yields
    ------
    t : ndarray of shape (rows,), s
        The time column.
    volts : ndarray of shape (rows, strips), V

    Examples
    --------
    >>> import pathlib, tempfile, rig
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "scan.csv"
    >>> _ = path.write_text("Time,s1,s2\n0.000,2.5,2.4\n0.002,2.6,2.4\n0.004,2.7,2.4\n")
    >>> [(t.tolist(), v.shape) for t, v in rig.iter_daq(path)]  # one block: a small file
    [([0.0, 0.002, 0.004], (3, 2))]
    """
    try:
        yield from _iter_daq(Path(path), chunk_rows)
    except UnicodeDecodeError as err:
        raise DAQError(f"DAQ file {str(path)!r} is not text (CSV): {err.reason}") from err


def _iter_daq(p: Path, chunk_rows: int):
    """Blocks of at most about ``chunk_rows`` rows.

    Parsed by pyarrow's streaming CSV reader (every column read as float64; "nan" and empty
    fields become NaN, which the volts' checks then name).
    """
    import pyarrow as pa
    from pyarrow import csv

    try:
        fh = p.open("rb")
    except OSError as err:
        raise DAQError(f"DAQ file {str(p)!r} cannot be read: {err.strerror}") from err
    with fh:
        first = fh.readline().decode("utf-8").strip()
        if not first:
            return
        fields = first.split(",")
        try:
            [float(v) for v in fields]
            header = 0
        except ValueError:
            header = 1
        if len(fields) < 2:
            raise DAQError(f"{p.name}: needs a time column and one column per strip")
        if header and not fh.readline().strip():  # a header and nothing after it
            return
        read = csv.ReadOptions(
            skip_rows=header,
            autogenerate_column_names=True,
            # bytes a block (a row of the SI's file is ~40): the reader keeps some tens of
            # blocks in flight, so a megabyte's block bounds its memory near 40 MB
            block_size=max(1 << 12, min(chunk_rows * 48, 1 << 20)),
        )
        types = {f"f{k}": pa.float64() for k in range(len(fields))}
        row = header
        try:
            reader = csv.open_csv(str(p), read_options=read, convert_options=csv.ConvertOptions(
                column_types=types, strings_can_be_null=False))  # fmt: skip
            for batch in reader:
                if batch.num_rows == 0:
                    continue
                a = np.column_stack([c.to_numpy(zero_copy_only=False) for c in batch.columns])
                yield a[:, 0], a[:, 1:]
                row += batch.num_rows
        except pa.ArrowInvalid as err:
            msg = str(err).splitlines()[0]
            what = "change the column count" if "columns" in msg else f"are not numbers ({msg})"
            raise DAQError(f"{p.name}: the rows from line {row + 1} on {what}") from err


def read_daq(path) -> tuple[np.ndarray, np.ndarray]:
    r"""A whole DAQ file: (time s, volts of shape (rows, strips)).

    Parameters
    ----------
    path : str or path-like
        In the SI's layout (:func:`iter_daq`).

    Returns
    -------
    t : ndarray of shape (rows,), s
    volts : ndarray of shape (rows, strips), V

    Examples
    --------
    >>> import pathlib, tempfile, rig
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "scan.csv"
    >>> _ = path.write_text("Time,s1,s2\n0.000,2.5,2.4\n0.002,2.6,2.4\n")
    >>> t, v = rig.read_daq(path)
    >>> t.tolist(), v.tolist()
    ([0.0, 0.002], [[2.5, 2.4], [2.6, 2.4]])
    """
    chunks = list(iter_daq(path))
    if not chunks:
        raise DAQError(f"{Path(path).name}: holds no samples")
    ts, vs = zip(*chunks, strict=True)
    return np.concatenate(ts), np.concatenate(vs)
