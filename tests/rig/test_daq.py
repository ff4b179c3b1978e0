"""DAQ recordings of the SI's rig, cut by fixed periods as the seed's R code does."""

from pathlib import Path

import numpy as np
import pytest

import rig

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

R0 = np.array([28.0, 30.0, 32.0])  # kOhm per strip


def volts(r):
    """The divider's voltage (30 kOhm reference, 5 V) for a strip resistance r."""
    return 5.0 * r / (30.0 + r)


def write_daq(path, v, rate=500.0):
    t = np.arange(v.shape[0]) / rate
    with path.open("w") as fh:
        fh.write("Time,strip1,strip2,strip3\n")
        np.savetxt(fh, np.column_stack([t, v]), delimiter=",", fmt="%.9f")


def discrete_daq(path, layout, image, drift=0.0):
    """A recording laid out as ``layout`` says: each touch a rise to ``image``'s dR/R
    (strips, ny, nx) and a slow fall, the baseline drifting by ``drift`` per touch."""
    n = layout.samples_needed() + 50
    r = np.tile(R0, (n, 1))
    t = np.arange(layout.period) / layout.period
    shape = np.where(t < 0.2, 0.0, np.exp(-(t - 0.2) * 3.0))  # peak 1 at t = 0.2
    for k, (a, b) in enumerate(layout.touches()):
        iy, ix = divmod(k, layout.nx)
        base = R0 * (1 + drift * k)
        r[a:b] = base * (1 + image[:, iy, ix][None, :] * shape[:, None])
    write_daq(path, volts(r))


def test_the_layout_defaults_are_the_r_codes():
    d = rig.DAQLayout()
    assert (d.nx, d.ny, d.period, d.row_delay, d.skip, d.offset) == (66, 25, 6999, 49990, 99, 1000)
    assert d.baseline_samples == 400 and d.rate_hz == 500.0
    # R: truncdat[((i-1) + (j-1)*x)*period + 1001 + (j-1)*delay ...] after dropping 99 rows
    t = d.touches()
    assert len(t) == 1650 and t[0] == (1099, 1099 + 6999)
    i, j = 66, 25  # the last touch, 1-based as in R
    start = ((i - 1) + (j - 1) * 66) * 6999 + 1001 + (j - 1) * 49990 + 99 - 1
    assert t[-1] == (start, start + 6999)
    c = rig.DAQLayout(kind="continuous")
    assert (c.ny, c.sweep, c.step, c.skip, c.offset) == (24, 24994, 54986, 0, 54986)
    # R: fwd line i = dat[(i*stepTime + 1):(i*stepTime + sweepTime)], i = 1..y-1
    assert c.sweeps()[0] == (54986, 54986 + 24994, 54986 + 24994, 54986 + 2 * 24994)
    assert c.sweeps()[-1][0] == 24 * 54986


def test_a_discrete_daq_scan_gives_its_image(tmp_path):
    layout = rig.DAQLayout(
        nx=5, ny=3, period=60, row_delay=40, skip=9, offset=50, baseline_samples=10
    )
    rng = np.random.default_rng(1)
    image = rng.uniform(0.0, 0.2, (3, 3, 5))
    path = tmp_path / "scan.csv"
    discrete_daq(path, layout, image)
    got = rig.process_daq(path, layout, cutoff_hz=None)
    assert got.kind == "discrete" and got.recorded == got.expected == 15
    np.testing.assert_allclose(got.images["touch"], image, atol=2e-6)  # float32, 9 digits
    assert got.extent == (0.0, 2.0, 0.0, 1.0)
    # A per-touch baseline (each touch's first samples, before the rise) sees the same.
    per = rig.process_daq(path, layout, baseline="per_touch", cutoff_hz=None)
    np.testing.assert_allclose(per.images["touch"], image, atol=2e-6)


def test_per_touch_baselines_take_out_the_drift(tmp_path):
    layout = rig.DAQLayout(
        nx=4, ny=2, period=80, row_delay=0, skip=0, offset=40, baseline_samples=10
    )
    image = np.full((3, 2, 4), 0.1)
    path = tmp_path / "drift.csv"
    discrete_daq(path, layout, image, drift=0.01)
    glob = rig.process_daq(path, layout, cutoff_hz=None).images["touch"]
    per = rig.process_daq(path, layout, baseline="per_touch", cutoff_hz=None).images["touch"]
    np.testing.assert_allclose(per, image, atol=2e-6)
    assert glob[0, 1, 3] > glob[0, 0, 0] + 0.05  # the drift piles up under a global one


def test_a_continuous_daq_scan_gives_forward_and_backward_images(tmp_path):
    layout = rig.DAQLayout(kind="continuous", nx=11, ny=3, sweep=100, step=260, offset=260)
    n = layout.samples_needed() + 10
    r = np.tile(R0, (n, 1))
    x = np.linspace(0.0, 1.0, 100)
    for k, (a, b, c, d) in enumerate(layout.sweeps()):
        bump = 0.1 * (k + 1) * np.exp(-(((x - 0.3) / 0.05) ** 2))
        r[a:b] = R0 * (1 + bump[:, None])
        r[c:d] = R0 * (1 + bump[::-1, None])  # the same place, met on the way back
    path = tmp_path / "raster.csv"
    write_daq(path, volts(r))
    got = rig.process_daq(path, layout)
    fwd, back = got.images["forward"], got.images["backward"]
    assert fwd.shape == back.shape == (3, 3, 11)
    np.testing.assert_allclose(fwd, back, atol=1e-5)  # one orientation for both
    assert np.all(np.argmax(fwd, axis=2) == 3)  # x = 0.3 of the sweep: pixel 3 of 0..10
    np.testing.assert_allclose(fwd.max(axis=2)[0], [0.1, 0.2, 0.3], rtol=0.05)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"period": 0}, r"daq.period=0 must be a whole number >= 1"),
        ({"skip": -1}, r"daq.skip=-1 samples must be a whole number >= 0"),
        ({"kind": "raster"}, r"daq.kind='raster'"),
        ({"pitch": 0.0}, r"daq.pitch=0 mm must be finite and > 0"),
        ({"kind": "continuous", "sweep": 100, "step": 150}, r"daq.step=150 samples is shorter"),
        ({"origin": (True, 0.0)}, r"daq.origin=True mm \(each of \(x, y\)\) must be a finite"),
        ({"origin": ("1", 2)}, r"daq.origin='1' mm \(each of \(x, y\)\) must be a finite"),
        ({"origin": (float("nan"), 2)}, r"daq.origin=nan mm"),
        ({"origin": 5}, r"daq.origin=5 must be \(x, y\) in mm"),
        ({"rate_hz": 1e12}, r"daq.rate_hz=1e\+12 Hz is more than 1e\+06 Hz"),
        ({"pitch": 1e9}, r"daq.pitch=1e\+09 mm is more than 1000 mm"),
    ],
)
def test_bad_layouts_name_the_parameter(kw, match):
    with pytest.raises(rig.PlanError, match=match):
        rig.DAQLayout(**kw)


def test_a_recording_too_short_for_the_layout_is_refused(tmp_path):
    path = tmp_path / "short.csv"
    write_daq(path, volts(np.tile(R0, (500, 1))))
    # a file too small to hold the layout's rows is refused before it is read
    with pytest.raises(rig.DAQError, match=r"short.csv holds \d+ bytes; .* need 12749209"):
        rig.process_daq(path)
    near = rig.DAQLayout(nx=2, ny=1, period=250, skip=0, offset=10)  # 510 samples
    with pytest.raises(rig.DAQError, match=r"short.csv holds 500 samples; .* need 510"):
        rig.process_daq(path, near)
    lay = rig.DAQLayout(nx=2, ny=1, period=100, skip=0, offset=0)
    with pytest.raises(rig.PlanError, match=r"global baseline needs samples before"):
        rig.process_daq(path, lay)
    with pytest.raises(rig.PlanError, match=r"daq.baseline_samples=400 .* daq.period=100"):
        rig.process_daq(path, lay, baseline="per_touch")


def test_the_example_layout_is_the_seeds():
    assert rig.DAQLayout.from_toml(EXAMPLES / "si_daq.toml") == rig.DAQLayout()


def test_an_empty_daq_file_is_refused_by_name(tmp_path):
    """(read_daq of an empty file once raised a bare ValueError from unpacking.)"""
    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    with pytest.raises(rig.DAQError, match=r"empty\.csv: holds no samples"):
        rig.read_daq(empty)
    header = tmp_path / "header.csv"
    header.write_text("Time,s1,s2\n")  # (was: "the rows from line 2 on change the column count")
    with pytest.raises(rig.DAQError, match=r"header\.csv: holds no samples"):
        rig.read_daq(header)
