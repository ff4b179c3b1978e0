"""The virtual sensor: the sketch's protocol on a real pseudo-terminal, and its physics."""

import os

import numpy as np
import pytest

import rig

E = 0.01  # the strain of a touch


def press(x, y, depth):
    """A field: strain E on every strip while the finger is pressed in, else 0."""
    return np.where(np.asarray(depth)[:, None] > 0, E, 0.0) * np.ones((1, 3))


def run(sensor, z_of_t, seconds, start=0.0):
    """Sample ``seconds`` of simulated time from ``start``; read the frames off the device."""
    sensor._boot(0.0)
    sensor.tick(0.0)
    parser = rig.FrameParser()
    frames = []
    dt = sensor.period()
    os.set_blocking(sensor._slave, False)
    for t0 in np.arange(start, start + seconds, 50 * dt):
        t = t0 + dt * np.arange(50)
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
    # the S14 shape alone: no streaking or break-in on top
    s = rig.VirtualSensor(press, rig.SensorModel(seed=3, streak=0.0, mullins=0.0))
    yield s
    s.close()


def response(model, strain_of_t, seconds, start=0.0):
    """(t, dR/R per strip) of ``model`` under a strain that depends on time only."""

    def field(x, y, depth):
        return np.asarray(depth)[:, None] * np.ones((1, 3))  # the "depth" carries it

    s = rig.VirtualSensor(field, model)
    try:
        _, frames = run(s, lambda t: -strain_of_t(t), seconds, start)
    finally:
        s.close()
    t = np.array([f.t_us for f in frames]) / 1e6 + start
    r = rig.resistance(rig.adc_to_volts([f.adc for f in frames]), model.r_ref, model.v_supply)
    return t, rig.delta_r(r, np.asarray(model.r0))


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
    slow = rig.SensorModel(drift_per_hour=1.0, noise_v=0.0, supply_noise_per_hour=0.0)
    s = rig.VirtualSensor(press, slow)
    try:
        r = []
        for start in (0.0, 1800.0):  # half an hour on: R0 up by half
            _, frames = run(s, lambda t: np.ones_like(t), 0.2, start)
            r.append(rig.resistance(rig.adc_to_volts([f.adc for f in frames]))[:, 1].mean())
        assert r[1] / r[0] == pytest.approx(1.5, rel=0.02)  # the baseline drifts as it says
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
        ({"streak": -0.1}, r"streak=-0.1 per s"),
        ({"streak_s": 0.0}, r"streak_s=0.0 s must be finite and > 0"),
        ({"mullins": 1.0}, r"mullins=1.0 must be a fraction"),
        ({"supply_noise_per_hour": float("nan")}, r"supply_noise_per_hour=nan V"),
        ({"mullins_exposure": True}, r"mullins_exposure=True strain s"),
        ({"drift_per_hour": 3600.0}, r"drift_per_hour=3600.0 must be a fraction in -1..1"),
        ({"streak_strain": 1e-300}, r"streak_strain=1e-300 strain must be at least 1e-6"),
    ],
)
def test_bad_sensor_models_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        rig.SensorModel(**kw)


QUIET = {"noise_v": 0.0, "supply_noise_per_hour": 0.0, "drift_per_hour": 0.0, "seed": 1}


def test_streaking_grows_with_the_depth_of_a_touch_s22b_s22d():
    """S22b: "not returning to the baseline for quite some time after the membrane was
    deflected"; S22d: "smaller deflections result in less viscoelastic deformation"."""
    m = rig.SensorModel(**(QUIET | {"noise_v": 0.005}))  # noise: it dithers the ADC's steps
    out = {}
    for e in (0.04, 0.08):
        t, dr = response(m, lambda t, e=e: np.where((t >= 1) & (t < 2), e, 0.0), 30.0)
        peak = dr[(t > 1) & (t < 2), 0].max()
        out[e] = peak, dr[np.abs(t - 7) < 0.5, 0].mean(), dr[np.abs(t - 27) < 0.5, 0].mean()
    (p1, a1, _), (p2, a2, b2) = out[0.04], out[0.08]
    gf = m.gauge_factor
    # 5 s after release (the fast residual gone): the streak, of the model's size ...
    left = m.streak * gf * 0.04 * 0.04 / m.streak_strain * np.exp(-5.0 / m.streak_s)
    assert a1 == pytest.approx(left, rel=0.1)
    # ... that grows as the strain squared: twice the deflection, twice its share of the peak
    assert a2 / a1 == pytest.approx(4.0, rel=0.1)
    assert (a2 / p2) / (a1 / p1) == pytest.approx(2.0, rel=0.1)
    # ... and lasts: 20 s later it has fallen by exp(-20 s / streak_s) only
    assert b2 / a2 == pytest.approx(np.exp(-20.0 / m.streak_s), rel=0.1)


def test_conditioning_drops_after_the_first_set_s15_s17():
    """S15-S17: three touches a set, four sets; the signal falls as the test goes on; with
    each set's baseline subtracted, a large drop after the first set and little after."""
    m = rig.SensorModel(**QUIET)

    def strain(t):
        k = np.floor(t / 3.0)  # a touch every 3 s: 1 s pressed; a set every 12 s
        on = (t - 3.0 * k >= 1.0) & (t - 3.0 * k < 2.0) & (k % 4 < 3)
        return np.where(on, 0.02, 0.0)

    t, dr = response(m, strain, 48.0)
    x = dr[:, 0]
    peaks, bases = [], []
    for n in range(4):
        base = x[(t > 12 * n + 0.5) & (t < 12 * n + 1.0)].mean()  # before the set's first
        bases.append(base)
        peaks.append(
            [x[(t > 12 * n + 3 * j + 1) & (t < 12 * n + 3 * j + 2)].max() for j in range(3)]
        )
    peaks = np.array(peaks)
    # S15/S16: the response decreased as the test went on (over each touch's own level:
    # its streak builds up as fast, so the raw peaks hardly fall here)
    level = [x[(t > 12 * n + 3 * j + 0.5) & (t < 12 * n + 3 * j + 1)].mean()
             for n in range(4) for j in range(3)]  # fmt: skip
    rise = peaks.ravel() - np.array(level)
    assert np.all(np.diff(rise) <= 0.004)  # (an ADC step)
    assert rise[-1] < rise[0] - 0.5 * m.mullins * 0.28
    adjusted = peaks.mean(axis=1) - np.array(bases)  # S17: each set's baseline subtracted
    drops = -np.diff(adjusted)
    assert drops[0] > 3 * max(drops[1], drops[2], 1e-9)
    assert drops[0] > 0.5 * m.mullins * m.gauge_factor * 0.02


def test_the_supply_gets_noisier_the_longer_it_is_on():
    """S15: the supply "became noisy when it was left on for extended periods"."""
    m = rig.SensorModel(noise_v=0.002, supply_noise_per_hour=0.004, drift_per_hour=0.0)
    s = rig.VirtualSensor(press, m)
    try:
        spread = []
        for start in (0.0, 3600.0):
            _, frames = run(s, lambda t: np.ones_like(t), 2.0, start)
            spread.append(rig.adc_to_volts([f.adc for f in frames]).std(axis=0).mean())
    finally:
        s.close()
    assert spread[1] == pytest.approx(3 * spread[0], rel=0.25)  # 2 mV, then 2 + 4 mV


def test_without_history_is_the_two_state_model_switched_off():
    m = rig.SensorModel(**QUIET).without_history()
    t, dr = response(m, lambda t: np.where((t >= 1) & (t < 2), 0.02, 0.0), 4.0)
    assert dr[(t > 1.2) & (t < 2), 0].mean() == pytest.approx(m.gauge_factor * 0.02, rel=0.02)
    assert np.abs(dr[t > 2.1, 0]).max() < 0.005  # nothing left after release


def test_the_membrane_relaxes_over_a_gap_in_the_samples():
    """The sketch rebooting leaves a gap without samples: the membrane's states go on
    relaxing through it (they once stepped one sample period per call)."""
    m = rig.SensorModel(**QUIET)
    s = rig.VirtualSensor(lambda x, y, d: np.tile(np.clip(d, 0, None)[:, None] * 0.05, (1, 3)), m)
    try:
        s.booted_at, s._header_due = 0.0, None
        t = np.arange(0, 5, 1 / 500)
        s.sample(t, np.column_stack([np.zeros((t.size, 2)), np.full(t.size, -1.0)]))
        held = s._m3.copy()
        s.sample(np.array([25.0]), np.array([[0.0, 0.0, 5.0]]))  # released, 20 s on
        assert s._m3 == pytest.approx(held * np.exp(-20.0 / m.streak_s), rel=0.01)
    finally:
        s.close()


@pytest.mark.parametrize("c", [0.0, 0.3, 0.9998, 1.0 - 1e-12, 1.0])
def test_the_lags_are_lfilters_to_the_bit(c):
    """The sensor's first-order lags give what scipy.signal.lfilter does, the same
    doubles: over any split of the samples into batches (the state carried), and a
    sample that is not finite spoils only those after it."""
    from scipy.signal import lfilter

    from rig.sim.sensor import first_order

    rng = np.random.default_rng(7)
    x, y0 = rng.normal(size=(500, 3)), rng.normal(size=3)
    b = 1.0 - c if c < 1.0 else 1e-3
    want, _ = lfilter([b], [1.0, -c], x, axis=0, zi=(c * y0)[None, :])
    np.testing.assert_array_equal(first_order(b, c, x, y0), want)
    cuts = np.sort(rng.choice(np.arange(1, 500), size=6, replace=False))
    parts, state = [], y0
    for part in np.split(x, cuts):
        parts.append(first_order(b, c, part, state))
        state = parts[-1][-1]
    np.testing.assert_array_equal(np.concatenate(parts), want)
    assert first_order(b, c, x[:0], y0).shape == (0, 3)
    x[200, 1] = np.inf
    got = first_order(b, c, x, y0)
    assert np.isfinite(got[:200]).all() and np.isfinite(got[:, [0, 2]]).all()
