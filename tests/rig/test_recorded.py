"""Processing a recorded scan, from a recording written here sample by sample: a known
image in, the same image out (no CAD, no virtual rig: fast enough to run under
mutation testing)."""

import json

import numpy as np
import pytest

import rig
from rig.scan._record import sample_dtype

NX, NY, STRIPS, N, LEAD, RATE = 4, 3, 2, 400, 300, 500.0
R_REF, V = 30.0, 5.0


def plan_dict() -> dict:
    plan = rig.plan_dict(rig.DiscretePlan(nx=NX, ny=NY, pitch=0.5, origin=(1.0, 2.0)))
    return json.loads(json.dumps(plan))


def write(path, peaks, lost=(), drop_events=(), drift=0.0):
    """A scan directory as run_scan writes it: the lead-in (the baseline), then per
    touch N samples whose resistance rises by ``peaks[i]`` (dR/R) and decays. Frames
    ``lost`` (sample numbers) are left out, their seq numbers skipped; the strip's
    resistance at rest drifts up by ``drift`` per touch."""
    path.mkdir()
    head = {"format": "fingerdesign-scan 1", "plan": plan_dict()}
    head["sensor"] = {"strips": STRIPS, "rate_hz": RATE}
    (path / "scan.json").write_text(json.dumps(head))
    t0, dt = 50.0, 1 / RATE
    ev = [{"e": "session", "t": t0 - 1, "s": 1}, {"e": "baseline_start", "t": t0, "s": 1}]
    ev.append({"e": "baseline_done", "t": t0 + (LEAD - 1) * dt, "s": 1})
    total = LEAD + NX * NY * N
    r = np.full((total, STRIPS), R_REF)
    t = np.arange(N) * dt
    # the descent first (a per-touch baseline's samples), then the rise and the decay
    shape = np.where(t < 0.15, 0.0, np.where(t < 0.25, (t - 0.15) / 0.1, np.exp(-(t - 0.25) / 0.3)))
    for i in range(NX * NY):
        a = LEAD + i * N
        r[a : a + N] *= (1 + drift * (i + 1)) * (1 + peaks[i][None, :] * shape[:, None])
        if i not in drop_events:
            ev.append({"e": "touch_start", "t": t0 + a * dt - 1e-4, "s": 1, "i": i}
                      | {"ix": i % NX, "iy": i // NX})  # fmt: skip
            ev.append({"e": "touch_done", "t": t0 + (a + N - 1) * dt, "s": 1, "i": i})
    ev.append({"e": "finished", "t": t0 + total * dt, "s": 1})
    (path / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in ev))
    volts = V * r / (R_REF + r)
    k = np.setdiff1d(np.arange(total), np.asarray(lost, dtype=int))
    rec = np.zeros(k.size, dtype=sample_dtype(STRIPS))
    rec["session"], rec["seq"], rec["t_us"] = 1, k, np.rint(k * dt * 1e6).astype(np.int64)
    late = np.random.default_rng(3).uniform(5e-4, 3e-3, k.size)  # arrivals, in order
    rec["host"] = np.maximum.accumulate(t0 + k * dt + late)
    rec["adc"] = np.rint(volts[k] / V * 1023)
    (path / "samples.bin").write_bytes(rec.tobytes())


@pytest.fixture
def peaks():
    return np.random.default_rng(7).uniform(0.02, 0.3, (NX * NY, STRIPS))


def expected(peaks):
    return peaks.T.reshape(STRIPS, NY, NX)


def test_a_recording_gives_back_its_image(tmp_path, peaks):
    write(tmp_path / "s", peaks)
    im = rig.process_scan(tmp_path / "s", cutoff_hz=None)
    assert (im.kind, im.expected, im.recorded, im.missing, im.gaps) == ("discrete", 12, 12, [], {})
    assert im.extent == (1.0, 2.5, 2.0, 3.0) and im.pitch == 0.5
    # the ADC's 10 bits: a count is ~0.4 % of the half-supply voltage
    np.testing.assert_allclose(im.main, expected(peaks), atol=0.01)
    # a baseline that drifts: each touch's own baseline takes it out, the global one not
    write(tmp_path / "d", peaks, drift=0.01)
    per = rig.process_scan(tmp_path / "d", baseline="per_touch", cutoff_hz=None)
    np.testing.assert_allclose(per.main, expected(peaks), atol=0.01)
    drifted = rig.process_scan(tmp_path / "d", cutoff_hz=None)
    d = 1 + 0.01 * np.arange(1, NX * NY + 1)
    want = (d[:, None] * (1 + peaks) - 1).T.reshape(STRIPS, NY, NX)
    np.testing.assert_allclose(drifted.main, want, atol=0.01)
    low = rig.process_scan(tmp_path / "s", cutoff_hz=5.0)  # the peak smoothed a little
    assert np.all(low.main <= im.main + 0.005) and np.all(low.main > 0.5 * im.main)
    assert rig.process_scan(tmp_path / "s", cutoff_hz=None, sigma=1.0).main.max() < im.main.max()


def test_touches_not_recorded_are_missing_not_zero(tmp_path, peaks):
    write(tmp_path / "s", peaks, drop_events=(0, 5))
    im = rig.process_scan(tmp_path / "s", cutoff_hz=None)
    assert im.recorded == 10 and im.missing == [0, 5]
    assert np.isnan(im.main[:, 0, 0]).all() and np.isnan(im.main[:, 1, 1]).all()
    ok = np.isfinite(im.main)
    np.testing.assert_allclose(im.main[ok], expected(peaks)[ok], atol=0.01)


def test_lost_frames_are_counted_per_touch_and_refused_unless_allowed(tmp_path, peaks):
    lost = [LEAD + 3 * N + 50, LEAD + 3 * N + 51, LEAD + 7 * N + 10]  # touches 3 and 7
    write(tmp_path / "s", peaks, lost=lost)
    with pytest.raises(rig.RecordError, match=r"2 touches lost sensor frames while recorded "
                       r"\(3 \(2 frames\), 7 \(1 frames\)\).*--allow-gaps"):  # fmt: skip
        rig.process_scan(tmp_path / "s", cutoff_hz=None)
    im = rig.process_scan(tmp_path / "s", cutoff_hz=None, allow_gaps=True)
    assert im.gaps == {3: 2, 7: 1} and im.summary()["gaps"] == {"3": 2, "7": 1}
    np.testing.assert_allclose(im.main, expected(peaks), atol=0.01)


def test_a_touch_off_the_plans_grid_is_refused(tmp_path, peaks):
    write(tmp_path / "s", peaks)
    p = tmp_path / "s" / "events.jsonl"
    p.write_text(p.read_text().replace('"ix": 1, "iy": 0', '"ix": 2, "iy": 0', 1))
    with pytest.raises(rig.RecordError, match=r"touch 1 at ix 2, iy 0 is not on the plan's "
                       r"4 x 3 grid"):  # fmt: skip
        rig.process_scan(tmp_path / "s")
    head = json.loads((tmp_path / "s" / "scan.json").read_text())
    write(tmp_path / "u", peaks)
    head["plan"]["nx"] = 3  # scan.json edited after the scan
    (tmp_path / "u" / "scan.json").write_text(json.dumps(head))
    with pytest.raises(rig.RecordError, match=r"is not on the plan's 3 x 3 grid"):
        rig.process_scan(tmp_path / "u")


@pytest.mark.parametrize(
    ("file", "edit", "message"),
    [
        ("events.jsonl", lambda t: t.replace("\n", "\n5\n", 1),
         r"events.jsonl' line 2: not an event object \(int\); the file is damaged"),
        ("events.jsonl", lambda t: t.replace(', "i": 0', "", 1),
         r"events.jsonl' line \d+: touch_start: no touch or line index \('i'\)"),
        ("events.jsonl", lambda t: t.replace('"t": 50.0', '"t": "soon"', 1),
         r"events.jsonl' line 2: baseline_start: no finite host time \('t'\)"),
        ("events.jsonl", lambda t: t.replace("\n", "\n\udcff\n", 1),  # a byte 0xff
         r"events.jsonl' line 2: not JSON \(UnicodeDecodeError: not UTF-8 text\)"),
        ("scan.json", lambda t: "[1, 2]", r"scan.json' is not a 'fingerdesign-scan 1' file"),
        ("scan.json", lambda t: t.replace('"sensor"', '"sensors"'),
         r"scan.json': 'sensor' must give strips \(1..64\) and rate_hz"),
        ("scan.json", lambda t: t.replace('"rate_hz": 500.0', '"rate_hz": 0'),
         r"scan.json': 'sensor' must give strips \(1..64\) and rate_hz \(0..100000 Hz\)"),
        ("scan.json", lambda t: t.replace('"discrete"', '"spiral"'),
         r"scan.json': 'plan' must be a plan with kind discrete or continuous"),
        ("scan.json", lambda t: t[: len(t) // 2], r"scan.json' cannot be read: not JSON text"),
    ],
)  # fmt: skip
def test_a_damaged_file_is_named_with_its_line(tmp_path, peaks, file, edit, message):
    write(tmp_path / "s", peaks)
    p = tmp_path / "s" / file
    p.write_bytes(edit(p.read_text()).encode("utf-8", "surrogateescape"))
    with pytest.raises(rig.RecordError, match=message) as err:
        rig.process_scan(tmp_path / "s")
    assert "\n" not in str(err.value)


def test_a_damaged_sample_is_named_by_its_record(tmp_path, peaks):
    write(tmp_path / "s", peaks)
    p = tmp_path / "s" / "samples.bin"
    original = p.read_bytes()
    data = bytearray(original)
    size = sample_dtype(STRIPS).itemsize
    rec = np.frombuffer(bytes(data[1000 * size : 1001 * size]), dtype=sample_dtype(STRIPS)).copy()
    rec["host"] = np.nan
    data[1000 * size : 1001 * size] = rec.tobytes()
    p.write_bytes(bytes(data))
    with pytest.raises(rig.RecordError, match=rf"samples.bin' record 1000 \(byte {1000 * size}\) "
                       r"is damaged"):  # fmt: skip
        rig.process_scan(tmp_path / "s")
    # a session the events never began (the last record: the order alone is kept)
    data = bytearray(original)
    last = np.frombuffer(bytes(data[-size:]), dtype=sample_dtype(STRIPS)).copy()
    last["session"] = 9
    data[-size:] = last.tobytes()
    p.write_bytes(bytes(data))
    n = len(data) // size - 1
    with pytest.raises(rig.RecordError, match=rf"samples.bin' record {n} .* is of session 9, "
                       "which no 'session' event"):  # fmt: skip
        rig.process_scan(tmp_path / "s")
    # a count beyond the 10-bit ADC, an arrival before the one before it, and the last
    # sample's clock run ahead by an hour: each would move pixels or the clock fit
    for k, field, value in ((700, "adc", 40000), (2000, "host", 0.0), (n, "t_us", 3.6e9)):
        data = bytearray(original)
        rec = np.frombuffer(bytes(data[k * size : (k + 1) * size]), dtype=sample_dtype(STRIPS))
        rec = rec.copy()
        rec[field] = rec[field] + value if field == "t_us" else value
        data[k * size : (k + 1) * size] = rec.tobytes()
        p.write_bytes(bytes(data))
        with pytest.raises(rig.RecordError, match=rf"samples.bin' record {k} .* is damaged"):
            rig.process_scan(tmp_path / "s")


def test_processing_options_and_the_plan_are_checked_first(tmp_path, peaks):
    write(tmp_path / "s", peaks)
    for kw, match in [
        ({"cutoff_hz": 300.0}, r"cutoff_hz=300 Hz must be at least 0.05 Hz .* and below 250 Hz"),
        ({"sigma": 0.0}, r"sigma=0.0 px must be > 0"),
        ({"baseline": "median"}, r"baseline='median' must be one of 'global', 'per_touch'"),
    ]:
        with pytest.raises(rig.PlanError, match=match):
            rig.process_scan(tmp_path / "s", **kw)
    p = tmp_path / "s" / "scan.json"
    head = json.loads(p.read_text())
    head["plan"]["pitch"] = -1.0
    p.write_text(json.dumps(head))
    with pytest.raises(rig.RecordError, match=r"scan.json': .*pitch"):
        rig.process_scan(tmp_path / "s")


LINES, SWEEP = 3, 241  # samples per sweep (0.48 s at 500 Hz)


def write_continuous(path, rows, sessions=1):
    """A continuous scan: per line a forward and a backward sweep whose dR/R is
    ``rows[line]`` (strips x samples) forward and the same reversed backward; lines
    from ``LINES // 2`` on in a second session when ``sessions == 2``."""
    path.mkdir()
    plan = json.loads(json.dumps(rig.plan_dict(rig.ContinuousPlan(length=5.5, lines_count=LINES))))
    head = {"format": "fingerdesign-scan 1", "plan": plan, "sensor": {"strips": STRIPS}}
    head["sensor"]["rate_hz"] = RATE
    (path / "scan.json").write_text(json.dumps(head))
    dt, ev, recs = 1 / RATE, [], []
    k, t0 = 0, 10.0
    for s in range(1, sessions + 1):
        todo = [i for i in range(LINES) if (i >= LINES // 2) == (s == 2) or sessions == 1]
        seq0 = k
        ev.append({"e": "session", "t": t0 + k * dt - 0.5, "s": s})
        ev.append({"e": "baseline_start", "t": t0 + k * dt, "s": s})
        r = [np.full((LEAD, STRIPS), R_REF)]
        k += LEAD
        ev.append({"e": "baseline_done", "t": t0 + (k - 1) * dt, "s": s})
        for i in todo:
            ev.append({"e": "line_start", "t": t0 + k * dt - 1e-4, "s": s, "i": i})
            for name, dr in (("fwd", rows[i]), ("back", rows[i][:, ::-1])):
                ev.append({"e": f"{name}_start", "t": t0 + k * dt - 1e-4, "s": s, "i": i})
                r.append(R_REF * (1 + dr.T))
                k += SWEEP
                ev.append({"e": f"{name}_done", "t": t0 + (k - 1) * dt + 1e-4, "s": s, "i": i})
            ev.append({"e": "line_done", "t": t0 + (k - 1) * dt + 2e-4, "s": s, "i": i})
        r = np.vstack(r)
        n = np.arange(seq0, k)
        rec = np.zeros(n.size, dtype=sample_dtype(STRIPS))
        rec["session"], rec["seq"] = s, n - seq0  # the sensor reboots: seq and clock anew
        rec["t_us"] = np.rint((n - seq0) * dt * 1e6).astype(np.int64)
        rec["host"] = t0 + n * dt + 1e-3
        rec["adc"] = np.rint(V * r / (R_REF + r) / V * 1023)
        recs.append(rec)
        k += 100  # the time between the sessions
    (path / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in ev))
    (path / "samples.bin").write_bytes(b"".join(x.tobytes() for x in recs))


@pytest.mark.parametrize("sessions", [1, 2])
def test_a_continuous_recording_gives_back_both_images(tmp_path, sessions):
    x = np.linspace(0.0, 1.0, SWEEP)
    rows = [np.stack([a * np.exp(-(((x - c) / 0.1) ** 2)) for a in (0.2, 0.1)])
            for c in (0.3, 0.5, 0.7)]  # fmt: skip
    write_continuous(tmp_path / "c", rows, sessions)
    im = rig.process_scan(tmp_path / "c")
    nx = 12  # 5.5 mm at the 0.5 mm pitch
    fwd, back = im.images["forward"], im.images["backward"]
    assert sorted(im.images) == ["backward", "forward"] and fwd.shape == (STRIPS, LINES, nx)
    assert (im.kind, im.recorded, im.missing, im.sessions) == ("continuous", 3, [], sessions)
    assert im.extent == (0.0, 5.5, 0.0, 1.0)
    want = np.stack([np.stack([np.interp(np.linspace(0, 1, nx), x, r[j]) for r in rows])
                     for j in range(STRIPS)])  # fmt: skip
    np.testing.assert_allclose(fwd, want, atol=0.01)
    np.testing.assert_allclose(back, want, atol=0.01)  # reversed back into the forward frame
    assert np.argmax(fwd[0, 0]) < np.argmax(fwd[0, 2])  # the bump moves along +x
    with pytest.raises(rig.PlanError, match="continuous scans use a global baseline"):
        rig.process_scan(tmp_path / "c", baseline="per_touch")


def test_a_line_beyond_the_plan_is_refused(tmp_path):
    rows = [np.zeros((STRIPS, SWEEP))] * LINES
    write_continuous(tmp_path / "c", rows)
    p = tmp_path / "c" / "events.jsonl"
    p.write_text(p.read_text().replace('"e": "line_start", "t"', '"e": "line_start", "x": 0, "t"')
                 .replace('"i": 2}', '"i": 7}'))  # fmt: skip
    with pytest.raises(rig.RecordError, match=r"line 7 is beyond the plan's 3 lines"):
        rig.process_scan(tmp_path / "c")


def test_the_images_share_one_colour_scale_and_show_missing_pixels():
    """A quiet strip's noise (0.001-0.004) must not look as bright as another strip's
    dots (0.4), and an untouched pixel is drawn grey, not as zero."""
    import io

    import matplotlib.image

    rng = np.random.default_rng(1)
    img = np.stack([rng.uniform(0.001, 0.004, (6, 12)), np.full((6, 12), 0.4)])
    img[0, 0, :6] = np.nan
    png = rig.save_png(img, (0.0, 5.5, 0.0, 2.5), 0.5, "touch")
    pix = matplotlib.image.imread(io.BytesIO(png))[..., :3]
    h, w = pix.shape[:2]
    pix = pix[:, : int(0.8 * w)]  # the panels, not the colour bar at the right
    top, bottom = pix[: h // 2], pix[h // 2 :]

    def share(panel, colour, tol=0.08):
        return float(np.mean(np.all(np.abs(panel - colour) < tol, axis=-1)))

    dark, bright = np.array([0.267, 0.005, 0.329]), np.array([0.993, 0.906, 0.144])
    assert share(top, dark) > 0.05 and share(top, bright) < 0.001  # quiet: dark
    assert share(bottom, bright) > 0.05  # the dots: bright
    assert share(top, np.array([0.8, 0.8, 0.8]), 0.02) > 0.001  # missing: grey


def test_lost_frames_and_a_backlog_read_at_once_are_not_damage(tmp_path, peaks):
    """A busy host reads a backlog in one chunk (one arrival time for seconds of the
    sensor's clock), and frames lost meanwhile leave a gap in seq whose time moves by
    the frames' count in periods: both are a real recording, processed as such; a time
    off the sensor's schedule by a few microseconds is not."""
    write(tmp_path / "s", peaks, lost=range(20, 290))  # 0.54 s of the lead-in lost
    p = tmp_path / "s" / "samples.bin"
    rec = np.fromfile(p, dtype=sample_dtype(STRIPS))
    rec["host"][15:200] = rec["host"][199]  # 185 records, 0.9 s of the clock, one read
    rec["host"] = np.maximum.accumulate(rec["host"])
    p.write_bytes(rec.tobytes())
    im = rig.process_scan(tmp_path / "s", cutoff_hz=None)
    assert im.recorded == im.expected and im.gaps == {}
    np.testing.assert_allclose(im.main, expected(peaks), atol=0.01)
    rec["t_us"][500] += 5  # off the 2000 us schedule
    p.write_bytes(rec.tobytes())
    with pytest.raises(rig.RecordError, match=r"samples.bin' record 500 .* is damaged"):
        rig.process_scan(tmp_path / "s")


def test_a_scan_is_discarded_whole_and_only_by_its_one_writer(tmp_path, peaks):
    write(tmp_path / "s", peaks)
    (tmp_path / "s" / "notes.txt").write_text("mine")
    holder = rig.ScanLock(tmp_path / "s").acquire()  # another scan writing here
    with pytest.raises(rig.RecordError, match="is being written by another scan"):
        rig.discard_scan(tmp_path / "s")
    assert (tmp_path / "s" / "samples.bin").exists()
    holder.release()
    rig.discard_scan(tmp_path / "s")
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == ["notes.txt"]
    rig.discard_scan(tmp_path / "s")  # nothing there: nothing to do


def test_plans_carry_their_serialisation_and_one_grid(tmp_path, peaks):
    for plan in (
        rig.DiscretePlan(nx=NX, ny=NY, pitch=0.5, origin=(1.0, 2.0)),
        rig.ContinuousPlan(length=5.5, lines_count=4, origin=(1.0, 2.0)),
    ):
        d = json.loads(json.dumps(rig.plan_dict(plan)))  # as scan.json holds it
        assert rig.plan_from_dict(d) == plan == type(plan).from_dict(plan.to_dict())
        other = rig.ContinuousPlan if isinstance(plan, rig.DiscretePlan) else rig.DiscretePlan
        wrong = rf"plan.kind='{d['kind']}' is not a {other.__name__}"
        with pytest.raises(rig.PlanError, match=wrong):
            other.from_dict(d)
        # one kind says what a plan is made of, its count and the image it is read by
        kind = rig.ScanKind.parse(d["kind"])
        assert plan.kind is kind and kind.plan_type is type(plan)
        assert [i.index for i in plan.items()] == list(range(plan.count))
        assert plan.items() == (plan.touches() if kind.item == "touch" else plan.lines())
    with pytest.raises(rig.PlanError, match=r"plan.kind='raster' must be 'discrete' or "):
        rig.plan_from_dict({**rig.plan_dict(plan), "kind": "raster"})
    assert rig.ContinuousPlan(length=5.5, lines_count=4, pitch=0.5).grid == rig.Grid(
        (0.0, 0.0), 0.5, 12, 4
    )
    g = rig.DiscretePlan(nx=NX, ny=NY, pitch=0.5, origin=(1.0, 2.0)).grid
    assert (g.nx, g.ny) == (NX, NY) and g.extent == (1.0, 2.5, 2.0, 3.0)
    write(tmp_path / "s", peaks)
    rec = rig.ScanRecord(tmp_path / "s")
    assert rec.plan.grid == g == rig.plan_from_dict(plan_dict()).grid
    assert rec.kind is rig.ScanKind.DISCRETE
    images = rig.process_scan(tmp_path / "s", cutoff_hz=None)
    assert images.extent == g.extent and images.main is images.images["touch"]


def test_a_line_done_without_its_sweeps_is_refused(tmp_path):
    """(A damaged events.jsonl: a line's done event without its sweeps' once raised a
    bare KeyError.)"""
    write_continuous(tmp_path / "c", [np.zeros((STRIPS, SWEEP))] * LINES)
    events = tmp_path / "c" / "events.jsonl"
    kept = [line for line in events.read_text().splitlines() if '"back_done"' not in line]
    events.write_text("\n".join(kept) + "\n")
    with pytest.raises(rig.RecordError, match=r"line 0 is done but lacks its back_done event"):
        rig.process_scan(tmp_path / "c")
