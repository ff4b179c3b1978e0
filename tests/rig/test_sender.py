"""The virtual GRBL board driven by a G-code sender nobody here wrote: grbl-streamer
(PyPI), over the board's pseudo-terminal as over a real Uno's port.

The sender connects as it would to a real Uno (soft reset, then ``$$``, ``$#`` and
``$G`` while it polls ``?``), streams a job the way it streams (line by line waiting
for each ``ok``, or counting characters against GRBL's 128-byte buffer) and must see
the job completed with the board Idle where the job left it.
"""

import threading
import time

import grbl_streamer  # a test dependency (pyproject), from PyPI
import numpy as np
import pytest

import rig

# A touch scan's worth of G-code, as a sender's user writes it: relative jogs, rapids
# with no feed, feeds, dwells queued back to back, a spindle word, comments.
JOB = """
G21 G90 (millimetres, absolute)
G0 Z1
G0 X2 Y1
G1 Z-0.5 F300
G4 P0.2
G4 P0.1
G1 Z1 F300
G91
G0 X0.5
G90
G1 Z-0.5 F300
G4 P0.2
G1 Z1
M3 S100 ; no spindle on this rig, accepted
M5
G1 X3.5 Y2 Z0.5 F500
G4 P0
"""
END = (3.5, 2.0, 0.5)


class Events:
    """What the sender tells its callback, kept for the test."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        # grbl-streamer's job_run streams from the caller's thread while its reader
        # thread streams on each ok: unguarded, the two can send a line twice and skip
        # another (seen: the board answered every line it got). Holding this while
        # job_run fills the buffer keeps its reader waiting at its next event.
        self.gate = threading.RLock()
        self.seen: list[tuple] = []
        self.booted = threading.Event()
        self.done = threading.Event()

    def __call__(self, event, *data) -> None:
        with self.gate, self.lock:
            self.seen.append((event, *data))
        if event == "on_boot":
            self.booted.set()
        elif event == "on_job_completed":
            self.done.set()

    def of(self, name: str) -> list[tuple]:
        with self.lock:
            return [e[1:] for e in self.seen if e[0] == name]


@pytest.fixture(scope="module")
def sim_port():
    # a stock GRBL 1.1 board powered up with the finger at the rig's mark (0, 0, 1)
    with rig.VirtualController(speedup=5, start=(0.0, 0.0, 1.0)) as board:
        yield board.port


@pytest.mark.parametrize("incremental", [True, False], ids=["send-response", "char-counting"])
def test_a_third_party_sender_completes_a_job(sim_port, incremental):
    ev = Events()
    g = grbl_streamer.GrblStreamer(ev)
    g.setup_logging()
    g.cnect(sim_port, 115200)
    try:
        assert ev.booted.wait(10), "no banner"
        g.poll_interval = 0.05
        g.poll_start()
        # its connect conversation ($$, then $# and $G from its poll thread) done first,
        # as when a user presses "run" on a connected machine; and the $G it asks again on
        # its first status report answered: its ok would count as a job line's (the sender
        # then fills the board's buffer past its 128 bytes), as on a real board
        deadline = time.monotonic() + 10
        while not (
            ev.of("on_hash_stateupdate")
            and ev.of("on_gcode_parser_stateupdate")
            and ("$132=200.000",) in ev.of("on_read")
            and ev.of("on_stateupdate")
            and not (g.gcode_parser_state_requested or g.hash_state_requested)
            # every line it wrote answered, its ok handled (it says its buffer's fill after)
            and len(ev.of("on_rx_buffer_percent")) >= len(ev.of("on_write"))
        ):
            assert time.monotonic() < deadline, "the sender never got the offsets and state"
            time.sleep(0.02)
        read = [v[0] for v in ev.of("on_read")]  # GRBL 1.1 lists $$ without comments
        assert "$110=500.000" in read and "$22=0" in read
        assert not ev.of("on_error"), ev.of("on_error")
        ev.done.clear()  # it says the (empty) job completed at boot
        g.incremental_streaming = incremental
        g.write(JOB)
        with ev.gate:
            g.job_run()
        assert ev.done.wait(60), f"the job never completed: {ev.seen[-5:]}"
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not (
            g.cmode == "Idle" and np.allclose(g.cmpos, END, atol=1e-3)
        ):
            time.sleep(0.05)
        assert not ev.of("on_error") and not ev.of("on_alarm")
        assert g.cmode == "Idle" and np.allclose(g.cmpos, END, atol=1e-3), (g.cmode, g.cmpos)
        # every line of its buffer (its preprocessor splits some) answered once, in order
        done = [n for n, _ in ev.of("on_processed_command")]
        assert done == list(range(g.buffer_size)) and g.buffer_size > len(JOB.split("G")) - 1
        # and the parser state it asks for once the job has ended (when it counts the
        # characters: sending line by line it does not know that the stream ended)
        deadline = time.monotonic() + 10
        modal = "[GC:G1 G54 G17 G21 G90"
        while not incremental and not any(v[0].startswith(modal) for v in ev.of("on_read")):
            assert time.monotonic() < deadline, ev.of("on_read")[-5:]
            time.sleep(0.02)
    finally:
        g.disconnect()
