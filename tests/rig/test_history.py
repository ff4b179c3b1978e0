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
from rig._analysis import check_options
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
