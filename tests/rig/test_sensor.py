"""The sensor sketch builds with Debian's AVR toolchain, runs in simavr, and its frames parse."""

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rig

SKETCH = Path(rig.__file__).parent / "firmware" / "fingersensor"  # (as installed)
_ANSI = re.compile(rb"\x1b\[[0-9;]*m")


def frame(seq, t, adc):
    """A frame as the sketch writes it (the checksum computed here independently)."""
    body = ",".join(str(v) for v in (seq, t, *adc))
    check = 0
    for ch in body.encode():
        check ^= ch
    return f"${body}*{check:02X}\n".encode()


@pytest.fixture(scope="module")
def elf(tmp_path_factory):
    build = tmp_path_factory.mktemp("build")
    run = subprocess.run(
        ["make", "-s", "-C", str(SKETCH), f"OBJDIR={build}"],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return build / "fingersensor_.elf"


@pytest.mark.debian
def test_the_sketch_compiles_with_the_avr_toolchain(elf):
    assert elf.exists() and elf.stat().st_size > 1000
    size = subprocess.run(["avr-size", str(elf)], capture_output=True, text=True, check=True)
    text, data, bss = (int(v) for v in size.stdout.splitlines()[1].split()[:3])
    assert text + data < 32 * 1024 and data + bss < 2048  # fits an ATmega328P


@pytest.mark.debian
def test_in_simavr_it_streams_frames_the_parser_accepts_at_500_hz(elf):
    assert shutil.which("simavr"), "scripts/setup installs Debian's simavr"
    # Read until 250 frames are in, not for a fixed time: how fast simulated time passes
    # depends on the host (a busy one gave 128 frames in 3 s), the frames' times do not.
    sim = subprocess.Popen(
        ["timeout", "120", "simavr", "-m", "atmega328p", "-f", "16000000", str(elf)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    parser, frames = rig.FrameParser(), []
    try:
        # simavr echoes the UART on stderr line by line, coloured, CR and LF shown as '.'
        for ln in sim.stderr:
            frames += parser.feed(_ANSI.sub(b"", ln.rstrip(b"\n")).rstrip(b".") + b"\n")
            if len(frames) >= 250:
                break
    finally:
        sim.terminate()  # (timeout passes it on to simavr)
        sim.wait()
        sim.stderr.close()
    assert parser.rate_hz == 500 and parser.strips == 3
    assert len(frames) >= 250
    assert parser.stats["corrupted"] == 0 and parser.stats["dropped"] == 0
    assert parser.stats["out_of_order"] == 0
    assert [f.seq for f in frames] == list(range(len(frames)))
    dt = np.diff([f.t_us for f in frames])
    assert np.all(dt == 2000)  # a fixed 500 Hz, on the board's own clock
    assert all(len(f.adc) == 3 for f in frames)


def test_parser_counts_drops_corruption_and_reordering():
    p = rig.FrameParser(strips=3)
    data = frame(0, 0, (1, 2, 3)) + frame(1, 2000, (1, 2, 3))
    bad = bytearray(frame(2, 4000, (1, 2, 3)))
    bad[5] ^= 0x01  # a flipped bit
    data += bytes(bad) + frame(5, 10000, (4, 5, 6)) + frame(4, 8000, (4, 5, 6))
    data += b"garbage\n" + frame(6, 12000, (4, 5)) + frame(7, 14000, (7, 8, 9))
    got = []
    for k in range(0, len(data), 7):  # arbitrary chunks: partial lines carry over
        got += p.feed(data[k : k + 7])
    assert [f.seq for f in got] == [0, 1, 5, 7]
    assert p.stats == {"frames": 4, "corrupted": 3, "dropped": 4, "out_of_order": 1}
    assert got[2] == rig.Frame(5, 10000, (4, 5, 6))


def test_sequence_numbers_wrap():
    p = rig.FrameParser()
    got = p.feed(frame(2**32 - 1, 0, (1,)) + frame(0, 2000, (1,)))
    assert [f.seq for f in got] == [2**32 - 1, 0] and p.stats["dropped"] == 0


def test_daq_files_in_the_si_layout_are_read_in_chunks(tmp_path):
    t = np.arange(1000) / 500.0
    v = np.column_stack([2.5 + 0.01 * np.sin(t * k) for k in (1, 2, 3)])
    path = tmp_path / "scan.txt"
    with path.open("w") as fh:
        fh.write("Time,Strip1,Strip2,Strip3\n")
        for row in np.column_stack([t, v]):
            fh.write(",".join(f"{x:.6f}" for x in row) + "\n")
    chunks = list(rig.iter_daq(path, chunk_rows=300))  # about 300 rows a block, by bytes
    sizes = [len(c[0]) for c in chunks]
    assert sum(sizes) == 1000 and len(sizes) >= 2 and max(sizes) <= 2 * 300
    tt, vv = rig.read_daq(path)
    np.testing.assert_allclose(tt, t, atol=1e-6)
    np.testing.assert_allclose(vv, v, atol=1e-6)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0,1\n0,1,2\n", r"change the column count"),
        ("0\n1\n", r"needs a time column"),
        ("t,v\n0,abc\n", r"are not numbers"),
        ("t,v\n0,1\n\n0.002,1\n0.004\n", r"the rows from line 2 on change the column count"),
        ("\udcff\udcfe0,1\n", r"DAQ file .* is not text \(CSV\)"),  # UTF-16's mark
        ("0,1\n0.002,\udcff\n", r"the rows from line 1 on are not numbers"),
    ],
)
def test_bad_daq_files_are_refused(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    with pytest.raises(rig.DAQError, match=match):
        rig.read_daq(path)
    with pytest.raises(rig.DAQError, match=r"cannot be read"):
        rig.read_daq(tmp_path / "missing.csv")


def test_a_reboot_header_restarts_the_sequence():
    """Opening the port reboots the board: seq starts again at 0, which is no disorder."""
    p = rig.FrameParser()
    data = b"#fingersensor 1 rate_hz=500 strips=3\n" + b"".join(
        frame(k, 2000 * k, (1, 2, 3)) for k in range(5)
    )
    data += b"#fingersensor 1 rate_hz=500 strips=3\n" + b"".join(
        frame(k, 2000 * k, (1, 2, 3)) for k in range(3)
    )
    assert [f.seq for f in p.feed(data)] == [0, 1, 2, 3, 4, 0, 1, 2]
    assert p.stats == {"frames": 8, "corrupted": 0, "dropped": 0, "out_of_order": 0}


def test_frames_count_after_the_newest_boot_and_a_later_reboot_ends_the_recording(tmp_path):
    """What waits on a port when it is opened (a stale boot's header and frames, then
    the header of the boot the open caused) is read, not flushed: a flush after the open
    can lose the new header. Only the newest boot's frames are recorded; a header after
    the first recorded frame is a reboot mid-session and stops the recorder."""
    import os
    import time

    import serial

    from rig._pty import Pty
    from rig.scan._record import ScanWriter
    from rig.scan._recorder import SensorRecorder

    head = b"#fingersensor 1 rate_hz=500 strips=3\r\n"
    pty = Pty()
    port = serial.Serial(pty.port, 115200, timeout=0.05)
    writer = ScanWriter(tmp_path, 3)
    writer.session = 1
    writer.event("session")  # (samples wait for it: none is on the disk before)
    rec = SensorRecorder(port, writer, 3)
    try:
        stale = frame(7, 900, (9, 9, 9)) + head + frame(40, 80000, (9, 9, 9))
        os.write(pty.master, stale + head + frame(0, 0, (1, 2, 3)) + frame(1, 2000, (1, 2, 3)))
        rec.start()
        deadline = time.monotonic() + 5
        while rec.count < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert rec.header.is_set() and rec.count == 2 and rec.error is None
        os.write(pty.master, head + frame(0, 0, (1, 2, 3)))
        rec.join(timeout=5)
        assert isinstance(rec.error, rig.ConnectionLost) and "rebooted" in str(rec.error)
    finally:
        rec.stop()
        port.close()
        pty.close()
        writer.close()
    samples = np.fromfile(tmp_path / "samples.bin", dtype=rig.scan._record.sample_dtype(3))
    assert samples["seq"].tolist() == [0, 1] and samples["adc"].tolist() == [[1, 2, 3]] * 2


def test_a_line_torn_by_a_reset_does_not_hide_the_next_record():
    """A board reset mid-line loses the line's end: the next record (the new boot's
    header, or a frame) then runs on from the torn piece; it still counts, the torn
    piece is corrupted."""
    p = rig.FrameParser()
    head = b"#fingersensor 1 rate_hz=500 strips=3\r\n"
    got = p.feed(frame(7, 900, (9, 9, 9))[:9] + head + frame(0, 0, (1, 2, 3)))
    assert p.headers == 1 and p.rate_hz == 500 and [f.seq for f in got] == [0]
    got = p.feed(frame(1, 2000, (1, 2, 3))[:6] + frame(2, 4000, (4, 5, 6)))
    assert [f.seq for f in got] == [2] and p.stats["corrupted"] == 2


class _LineByLine(rig.FrameParser):
    """The reference: every block line by line (the fast path never taken)."""

    def _block(self, block):
        return None


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(0, 6), st.sampled_from(["ok", "flip", "short", "head", "torn"])),
        max_size=40,
    ),
    st.lists(st.integers(1, 60), min_size=1, max_size=8),
)
def test_arrays_of_a_block_are_the_frames_line_by_line(steps, chunks):
    """The recorder's path (a block of well-formed lines converted at once) gives what
    the line-by-line parser gives, with the same counts, for any stream and chunking."""
    data, seq = b"", 0
    for gap, kind in steps:
        seq += gap  # 0 repeats a number (out of order), > 1 drops frames
        line = frame(seq, seq * 2000, (seq % 1024, 7, 1023))
        if kind == "flip":
            line = line[:3] + bytes([line[3] ^ 1]) + line[4:]
        elif kind == "short":
            line = frame(seq, seq * 2000, (1, 2))
        elif kind == "head":
            line = b"#fingersensor 1 rate_hz=500 strips=3\r\n"
        elif kind == "torn":
            line = line[:6]
        data += line
    fast, ref = rig.FrameParser(strips=3), _LineByLine(strips=3)
    got, want, k = [], [], 0
    for i in range(0, 10**6):
        n = chunks[i % len(chunks)]
        piece = data[k : k + n]
        if not piece:
            break
        k += n
        seqs, t, adc, boot = fast.records(piece)
        got += [(int(a), int(b), tuple(c.tolist()), int(d)) for a, b, c, d in
                zip(seqs, t, adc, boot, strict=True)]  # fmt: skip
        want += [(f.seq, f.t_us, f.adc, f.boot) for f in ref.feed(piece)]
    assert got == want and fast.stats == ref.stats and fast.headers == ref.headers


def test_the_encoder_and_the_parser_are_a_pair():
    counts = np.random.default_rng(1).integers(0, 1024, (500, 3))
    seqs = range(2**32 - 200, 2**32 + 300)  # across the wrap of seq
    seq_sent = [q % 2**32 for q in seqs]
    t = (np.arange(500) * 2000) % 2**32
    text = rig.encode_header(1, 500, 3) + "".join(rig.encode_frames(seq_sent, t, counts))
    p = rig.FrameParser(strips=3)
    got = p.records(text.encode("ascii"))
    assert (p.version, p.rate_hz, p.strips, p.headers) == (1, 500, 3, 1)
    np.testing.assert_array_equal(got[0], seq_sent)
    np.testing.assert_array_equal(got[1], t)
    np.testing.assert_array_equal(got[2], counts)
    assert p.stats == {"frames": 500, "corrupted": 0, "dropped": 0, "out_of_order": 0}
    assert rig.encode_frames([], [], np.zeros((0, 3))) == []


def test_the_writer_reads_its_sessions_clock_as_the_processing_will(tmp_path):
    """The scan's end waits until the newest sample reaches a host time on the clock
    the processing fits to the recording (the arrivals' lower line: a sample arrives
    after it is taken): the writer's reading of its own session is the record's."""
    import json

    from rig.scan._record import FORMAT, ScanWriter, sample_dtype

    head = {"format": FORMAT, "sensor": {"strips": 3, "rate_hz": 500},
            "plan": rig.plan_dict(rig.DiscretePlan(nx=1, ny=1))}  # fmt: skip
    (tmp_path / "scan.json").write_text(json.dumps(head))
    w = ScanWriter(tmp_path, 3)
    rng = np.random.default_rng(2)
    for session, n in ((1, 30_000), (2, 50_000)):  # a resumed scan: its second session
        w.session = session
        w.event("session")
        assert w.last_sample_time() is None  # no samples of its own yet
        rec = np.zeros(n, dtype=sample_dtype(3))
        rec["session"], rec["seq"] = session, np.arange(n)
        rec["t_us"] = np.arange(n) * 2000  # 500 Hz
        taken = 100.0 * session + rec["t_us"] / 50e6  # a sensor 50x the host's clock
        # read in chunks of ten, each once its last frame is in: a few ms late, now
        # and then (a busy host) 0.2 s
        late = rng.exponential(0.003, n // 10) + (rng.random(n // 10) < 1e-3) * 0.2
        last = taken.reshape(-1, 10)[:, -1] + late
        rec["host"] = np.maximum.accumulate(last).repeat(10)
        for chunk in np.array_split(rec, 37):
            w.samples(chunk)
    got = w.last_sample_time()
    w.close()
    want = rig.ScanRecord(tmp_path).last_sample_time(2)
    assert got == want
    newest = 200.0 + (n - 1) * 2000 / 50e6  # the host time the newest sample was taken
    assert abs(got - newest) < 0.01
