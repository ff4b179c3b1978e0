"""Streaking taken out in software: the sensor's history read from the recording itself.

The same scan (a synthetic field of dots under three strips, on the virtual rig) is
recorded twice: by the default sensor, whose touches leave a residue that carries
over to the next ones (its streaks), and by the same bench with a sensor that forgets
at once. The "history" baseline must bring the first close to the second, and leave
a recording without a history as the global baseline images it, to the bit.
"""

import numpy as np
import pytest

import rig
from rig.processing._analysis import check_options
from tests.rig.test_scan import SETUP, Dots

#: 24 x 6 touches at 0.5 mm over the dots, straight on (no wait between touches)
PLAN = rig.DiscretePlan(
    origin=(7.0, 3.0), pitch=0.5, nx=24, ny=6, touch_depth=0.5, dwell=0.5, period=0.0
)
DOTS = Dots(dots=((8.0, 5.5), (10.5, 4.0), (13.0, 5.0), (15.0, 4.5)), peak=(0.05, 0.04, 0.06, 0.03))


def record(tmp, name, model):
    sensor = rig.VirtualSensor(DOTS, model)
    out = tmp / name
    with rig.VirtualController(sensor=sensor, start=(0.0, 0.0, 1.0)) as sim:
        rig.run_scan(PLAN, out, sim.port, sim.sensor.port, SETUP)
    return out


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("history")
    model = rig.SensorModel(seed=4)
    return record(tmp, "streaky", model), record(tmp, "clean", model.without_history())


def corr(a, b):
    return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])


def test_history_takes_the_streaks_out(scans):
    streaky, clean = scans
    truth = rig.process_scan(clean).main  # what the same bench reads without a history
    raw = rig.process_scan(streaky).main
    fixed = rig.process_scan(streaky, baseline="history")
    per_touch = rig.process_scan(streaky, baseline="per_touch").main
    assert all(fixed.history[1].found)

    # the streaks: what the raw image has that the clean one (scaled) has not
    def excess(img):
        k = (img * truth).sum() / (truth * truth).sum()
        return float(np.abs(img - k * truth).sum() / np.abs(k * truth).sum())

    assert excess(raw) > 0.1  # the default sensor streaks visibly here
    assert excess(fixed.main) < 0.5 * excess(raw)
    assert excess(fixed.main) < excess(per_touch)  # the model's level, not the window's
    assert corr(fixed.main, truth) > corr(raw, truth) + 0.005
    assert "history: strip 0: up to" in fixed.history[1].summary()
    assert fixed.baseline == "history" and repr(fixed).endswith("baseline history)")


def test_history_changes_nothing_without_one(scans):
    _, clean = scans
    plain = rig.process_scan(clean)
    h = rig.process_scan(clean, baseline="history")
    assert not any(h.history[1].found)
    np.testing.assert_array_equal(h.main, plain.main)


def test_history_is_for_discrete_scans_and_known_baselines():
    with pytest.raises(ValueError, match="continuous scans use a global baseline"):
        check_options(rig.ScanKind.CONTINUOUS, "history", None, None, 500.0)
    with pytest.raises(ValueError, match=r"baseline='moving' must be one of 'global'"):
        check_options(rig.ScanKind.DISCRETE, "moving", None, None, 500.0)


def test_a_daq_recordings_history_too(tmp_path):
    """The SI's DAQ layout: a residue of every touch, decaying over 8 s, taken out."""
    lay = rig.DAQLayout(
        nx=20, ny=2, period=400, row_delay=0, skip=0, offset=200, baseline_samples=100
    )
    n = lay.samples_needed() + 10
    t = np.arange(n) / lay.rate_hz
    touch, residue = np.zeros(n), np.zeros(n)
    for k, (a, _) in enumerate(lay.touches()):
        on = slice(a + 150, a + 300)
        strength = 0.2 if k % 3 == 0 else 0.02
        touch[on] = strength
        t0 = t[a + 300]  # left at release
        residue[t > t0] += 0.05 * strength * np.exp(-(t[t > t0] - t0) / 8.0)
    r = 30.0 * (1 + touch + residue)
    v = 5.0 * r / (r + 30.0)
    path = tmp_path / "scan.csv"
    np.savetxt(path, np.column_stack([t, v]), delimiter=",", header="Time,strip1", comments="")
    clean = touch.reshape(1, -1)
    plain = rig.process_daq(path, lay, cutoff_hz=None)
    fixed = rig.process_daq(path, lay, baseline="history", cutoff_hz=None)
    truth = np.array([touch[a:b].max() for a, b in lay.touches()])
    assert fixed.history[1].found[0] and clean.max() == 0.2
    err_plain = np.abs(plain.main.ravel() - truth).max()
    err_fixed = np.abs(fixed.main.ravel() - truth).max()
    assert err_plain > 0.015 and err_fixed < 0.1 * err_plain


def synthetic(n=40, per=200, rate=100.0, residue=True, walk=0.0, seed=0):
    """Touches 2 s apart (every other one strong), each leaving a tenth of its integral
    per second decaying over 8 s (or nothing); a baseline that wanders by ``walk`` a
    sample. Returns (volts, segments, rate)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n * per) / rate
    touch, left = np.zeros_like(t), np.zeros_like(t)
    for k in range(n):
        touch[(t >= 2 * k + 0.5) & (t < 2 * k + 1)] = 0.2 if k % 2 == 0 else 0.02
        after = t >= 2 * k + 0.75
        if residue:
            left[after] += (
                0.005 * (10 if k % 2 == 0 else 1) * np.exp(-(t[after] - 2 * k - 0.75) / 8)
            )
    base = np.cumsum(rng.normal(0.0, walk, t.size)) if walk else 0.0
    r = 30.0 * (1 + touch + left + base)
    return (5.0 * r / (r + 30.0))[:, None], [(k * per, (k + 1) * per) for k in range(n)], rate


def test_a_sample_at_the_rail_does_not_hide_the_history():
    v, segs, rate = synthetic()
    v[3 * 200 + 60] = 5.0  # a touch's sample at the rail (R infinite), ...
    v[7 * 200 + 10] = np.nan  # ... and one lost in a window
    h = rig.touch_history(v, segs, 40, np.array([30.0]), rate, cutoff_hz=25.0)
    assert h.found[0] and np.all(np.isfinite(h.removed))


def test_a_wandering_baseline_is_not_taken_for_a_history():
    """A baseline that random-walks (no residue at all): the drift between knots and the
    residuals' correlation keep the F test near its level (it fired in 47 of 100 such
    scans when the drift was one line and the residuals taken as independent)."""
    found = 0
    for seed in range(20):
        v, segs, rate = synthetic(n=100, per=100, residue=False, walk=2e-5, seed=seed)
        found += bool(rig.touch_history(v, segs, 30, np.array([30.0]), rate).found[0])
    assert found <= 1


def test_too_few_touches_say_so():
    v, segs, rate = synthetic(n=6)
    h = rig.touch_history(v, segs, 40, np.array([30.0]), rate)
    assert not h.tested[0] and "too few touches to tell" in h.summary()
    assert h.as_dict() == {"tested": [False], "found": [False], "max_removed_dR_R": [0.0],
                           "decay_s": [None]}  # fmt: skip


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"rate_hz": 0.0}, r"rate_hz=0.0 Hz must be a finite number > 0"),
        ({"rate_hz": float("nan")}, r"rate_hz=nan Hz"),
        ({"before": 2.5}, r"before=2.5 samples must be a whole number"),
        ({"before": True}, r"before=True samples"),
        ({"segments": [(100, 0)]}, r"touch 0: samples 100..0 lie outside the recording"),
        ({"segments": [(-100, -1)]}, r"touch 0: samples -100..-1 lie outside"),
        ({"segments": [(0, 10**9)]}, r"touch 0: samples 0..1000000000 lie outside"),
        ({"segments": []}, r"segments is empty"),
        ({"global_baseline": np.array([0.0])}, r"global_baseline=\[0.0\] kOhm must be finite"),
        ({"global_baseline": np.array([30.0, 30.0])}, r"global_baseline holds 2 values for 1"),
        ({"volts": np.ones(100)}, r"volts has shape \(100,\): it must be \(samples, strips\)"),
    ],
)
def test_touch_history_refuses_what_it_cannot_read(change, match):
    v, segs, rate = synthetic(n=12)
    kw = {"volts": v, "segments": segs, "before": 40, "global_baseline": np.array([30.0]),
          "rate_hz": rate} | change  # fmt: skip
    with pytest.raises(rig.PlanError, match=match):
        rig.touch_history(**kw)
