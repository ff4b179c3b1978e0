"""The virtual sensor: the sketch's protocol on a real pseudo-terminal, and its physics."""

import os

import numpy as np
import pytest

import rig

E = 0.01  # the strain of a touch


def press(x, y, depth):
    """A field: strain E on every strip while the finger is pressed in, else 0."""
    return np.where(np.asarray(depth)[:, None] > 0, E, 0.0) * np.ones((1, 3))


def run(sensor, z_of_t, seconds):
    """Sample ``seconds`` of simulated time; read the frames off the device side."""
    sensor._boot(0.0)
    sensor.tick(0.0)
    parser = rig.FrameParser()
    frames = []
    dt = sensor.period()
    os.set_blocking(sensor._slave, False)
    for start in np.arange(0.0, seconds, 50 * dt):
        t = start + dt * np.arange(50)
        sensor.sample(t, np.column_stack([np.zeros((50, 2)), z_of_t(t)]))
        sensor.flush()
        while True:
            try:
                frames += parser.feed(os.read(sensor._slave, 1 << 16))
            except BlockingIOError:
                break
    return parser, frames


@pytest.fixture
def sensor():
    s = rig.VirtualSensor(press, rig.SensorModel(seed=3))
    yield s
    s.close()


def test_frames_follow_the_sketchs_protocol(sensor):
    parser, frames = run(sensor, lambda t: np.ones_like(t), 2.0)
    assert parser.rate_hz == 500 and parser.strips == 3
    assert parser.stats == {"frames": 1000, "corrupted": 0, "dropped": 0, "out_of_order": 0}
    assert [f.seq for f in frames] == list(range(1000))
    assert np.all(np.diff([f.t_us for f in frames]) == 2000)


def test_a_touch_has_the_shape_of_the_sis_figure_s14(sensor):
    # 1 s above the plate, 2 s pressed in, 3 s lifted again
    _, frames = run(sensor, lambda t: np.where((t >= 1) & (t < 3), -0.5, 1.0), 6.0)
    t = np.array([f.t_us for f in frames]) / 1e6
    volts = rig.adc_to_volts([f.adc for f in frames])
    r = rig.resistance(volts)
    m = sensor.model
    assert r[t < 1].mean(axis=0) == pytest.approx(m.r0, rel=0.01)  # the divider inverted
    dr = rig.lowpass(rig.delta_r(r, r[t < 1].mean(axis=0)), 40.0, 500.0).mean(axis=1)
    gf_e = m.gauge_factor * E
    peak = dr[(t >= 1) & (t < 1.2)].max()
    settled = dr[(t > 2.8) & (t < 3)].mean()
    # an immediate rise above the settled value (overshoot a - residual b), ...
    assert peak == pytest.approx(gf_e * (1 + m.overshoot - m.residual), rel=0.08)
    # ... a gradual drop to GF x strain while the touch lasts, ...
    assert settled == pytest.approx(gf_e, rel=0.05) and peak > 1.1 * settled
    # ... and after release a residue that returns to the baseline slowly (relax_s)
    residue = m.residual * gf_e * np.exp(-0.15 / m.relax_s)  # 0.1-0.2 s after release
    assert dr[(t > 3.1) & (t < 3.2)].mean() == pytest.approx(residue, rel=0.15)
    assert abs(dr[t > 5.5].mean()) < 0.05 * m.residual * gf_e


def test_noise_and_drift(sensor):
    _, frames = run(sensor, lambda t: np.ones_like(t), 4.0)
    v = rig.adc_to_volts([f.adc for f in frames])
    # 2 mV of noise on a 4.9 mV step: the counts dither over a few values
    assert 1 <= len(np.unique(np.array([f.adc[1] for f in frames]))) <= 6
    assert v.std(axis=0).max() < 0.006
    slow = rig.SensorModel(drift_per_hour=3600.0, noise_v=0.0)  # 1x R0 per second
    s = rig.VirtualSensor(press, slow)
    try:
        _, frames = run(s, lambda t: np.ones_like(t), 0.5)
        r = rig.resistance(rig.adc_to_volts([f.adc for f in frames]))
        assert r[-1, 1] > 1.3 * r[0, 1]  # the baseline drifts as the model says
    finally:
        s.close()


def test_faults_drop_and_garble_frames():
    s = rig.VirtualSensor(press, faults=rig.Faults(drop_frame_every=10, garble_frame_every=7))
    try:
        parser, _ = run(s, lambda t: np.ones_like(t), 1.0)
        st = parser.stats
        assert st["dropped"] >= 50 and st["corrupted"] >= 50
        assert st["frames"] + st["dropped"] == 500 - 1  # the last one may be the dropped one
    finally:
        s.close()


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"rate_hz": 0}, "rate_hz=0 Hz"),
        ({"gauge_factor": -1.0}, "gauge_factor=-1.0"),
        ({"r0": (30.0, -1.0)}, "r0="),
    ],
)
def test_bad_sensor_models_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        rig.SensorModel(**kw)
