"""Scan kinds as objects: a third kind is one module, and the whole chain takes it.

A toy kind, registered here as a user's module would register it: a discrete grid
touched in a serpentine (every other row right to left, saving the travel back), with
its own plan, run order, events check and imaging (a pixel per touch by the touch's
place, not its order). The preflight, the runner, the recording and the processing
take it by name (a design file too: tests/fingerdesign/test_design.py); the image it
makes is the grid's image.
"""

import dataclasses
import json
import pickle

import numpy as np
import pytest

import rig
from tests.rig.test_scan import G1, SETUP, Dots


@dataclasses.dataclass(frozen=True)
class SerpentinePlan(rig.DiscretePlan):
    """A discrete grid touched row by row, every other row from the right."""

    def touches(self):
        ox, oy = self.origin
        out = []
        for iy in range(self.ny):
            cols = range(self.nx) if iy % 2 == 0 else range(self.nx - 1, -1, -1)
            for ix in cols:
                x, y = ox + ix * self.pitch, oy + iy * self.pitch
                out.append(rig.Touch(len(out), ix, iy, x, y))
        return out


class Serpentine(rig.ScanKind):
    """Touches as the discrete kind makes them, in a serpentine; one pixel each."""

    name, item, unit = "serpentine", "touch", "touches"
    images = ("touch",)
    plan_type = SerpentinePlan

    def run(self, run, item):
        rig.ScanKind.DISCRETE.run(run, item)  # a touch is a touch

    def plan_for(self, scan, setup, **common):
        return SerpentinePlan(
            nx=scan.nx, ny=scan.ny, dwell=scan.dwell, period=scan.period, feed=setup.feed, **common
        )

    def check_events(self, rec, plan):
        where = {t.index: (t.ix, t.iy) for t in plan.touches()}
        for ev in rec.events:
            if ev["e"] == "touch_start" and where.get(ev["i"]) != (ev["ix"], ev["iy"]):
                raise rig.RecordError(f"touch {ev['i']} is not where the serpentine puts it")

    def imager(self, rec, volts, r0, options):
        plan, touches = rec.plan, rec.touches()
        places = {t.index: (t.ix, t.iy) for t in plan.touches()}
        sessions = {t.session for t in touches}
        assert sessions == {1}  # (the toy's scans run in one session)
        peaks = rig.touch_peaks(
            volts,
            [(t.start, t.stop) for t in touches],
            global_baseline=r0(1),
            cutoff_hz=options["cutoff_hz"],
            rate_hz=rec.rate_hz,
            r_ref=options["r_ref"],
            v_supply=options["v_supply"],
        )
        ix = np.array([places[t.index][0] for t in touches])
        iy = np.array([places[t.index][1] for t in touches])
        return rig.Imaged(
            images={"touch": rig.assemble(peaks, ix, iy, plan.nx, plan.ny)},
            expected=plan.count,
            done={t.index for t in touches},
            sessions=sessions,
            gaps={},
        )


@pytest.fixture
def serpentine():
    kind = rig.register_scan_kind(Serpentine())
    SerpentinePlan.kind = kind
    try:
        yield kind
    finally:
        del rig.SCAN_KINDS["serpentine"]


GRID = {"origin": (8.0, 5.0), "pitch": 0.5, "nx": 6, "ny": 3, "dwell": 0.3, "period": 0.0}


def _scan(plan, out, field):
    """A scan on a virtual rig whose sensor has no history (whose images do not depend
    on the order of the touches)."""
    sensor = rig.VirtualSensor(field, rig.SensorModel().without_history())
    with rig.VirtualController(speedup=50.0, sensor=sensor, start=(0.0, 0.0, 1.0)) as sim:
        return rig.run_scan(plan, out, sim.port, sim.sensor.port, setup=SETUP)


def test_a_registered_kind_runs_records_and_images(serpentine, tmp_path):
    field = Dots()
    plan = SerpentinePlan(**GRID)
    assert plan.kind is serpentine and rig.plan_from_dict(rig.plan_dict(plan)) == plan
    report = rig.preflight(plan, SETUP)
    assert report["kind"] == "serpentine" and report["count"] == 18 and report["seconds"] > 0
    summary = _scan(plan, tmp_path / "s", field)
    assert summary["kind"] == "serpentine"
    with (tmp_path / "s" / "events.jsonl").open() as f:
        events = [json.loads(line) for line in f]
    order = [(e["ix"], e["iy"]) for e in events if e["e"] == "touch_start"]
    assert order[5:8] == [(5, 0), (5, 1), (4, 1)]  # the second row from the right
    got = rig.process_scan(tmp_path / "s")
    assert got.kind is serpentine and got.recorded == 18 and got.missing == []
    # the grid's image, whatever the order: the same world scanned as the SI's grid
    _scan(rig.DiscretePlan(**GRID), tmp_path / "d", field)
    ref = rig.process_scan(tmp_path / "d")
    assert ref.main.shape == got.main.shape == (3, 3, 6)
    np.testing.assert_allclose(got.main, ref.main, atol=0.02 * np.abs(ref.main).max())
    assert np.corrcoef(got.main.ravel(), ref.main.ravel())[0, 1] > 0.99


def test_a_kind_offers_only_its_own_baselines(serpentine, tmp_path):
    rec = tmp_path / "s"
    _scan(SerpentinePlan(**{**GRID, "nx": 2, "ny": 1}), rec, Dots())
    with pytest.raises(rig.PlanError, match="serpentine scans use a global baseline"):
        rig.process_scan(rec, baseline="per_touch")
    with pytest.raises(rig.PlanError, match=r"daq\.kind='serpentine' has no DAQ layout"):
        rig.DAQLayout(kind="serpentine")


def test_an_unregistered_kind_is_refused_by_name():
    with pytest.raises(rig.PlanError, match=r"plan\.kind='serpentine' must be 'discrete' or"):
        rig.plan_from_dict({"kind": "serpentine", "nx": 2, "ny": 1})
    with pytest.raises(rig.PlanError, match="is not a ScanKind with a name"):
        rig.register_scan_kind(Serpentine)  # the class, not an instance


def test_a_kind_without_imaging_says_so(tmp_path):
    class Bare(Serpentine):
        name = "bare"
        imager = None

    kind = rig.register_scan_kind(Bare())

    @dataclasses.dataclass(frozen=True)
    class BarePlan(SerpentinePlan):
        pass

    BarePlan.kind, Bare.plan_type = kind, BarePlan
    try:
        _scan(BarePlan(**{**GRID, "nx": 2, "ny": 1}), tmp_path / "s", Dots())
        with pytest.raises(rig.PlanError, match="scan kind 'bare' has no imaging"):
            rig.process_scan(tmp_path / "s")
    finally:
        del rig.SCAN_KINDS["bare"]


def test_the_built_in_kinds_own_what_the_code_once_branched_on():
    d, c = rig.ScanKind.DISCRETE, rig.ScanKind.CONTINUOUS
    assert (d.item, d.unit, d.images, d.baselines) == (
        "touch",
        "touches",
        ("touch",),
        ("global", "per_touch", "history"),
    )
    assert (c.item, c.unit, c.images, c.baselines) == (
        "line",
        "lines",
        ("forward", "backward"),
        ("global",),
    )
    assert d == "discrete" and rig.scan_kind_of("continuous") is c
    assert pickle.loads(pickle.dumps(d)) is d  # the registered kind, not a copy


class Liar(Serpentine):
    """A kind whose step goes further than its plan's points say (a bug in a kind)."""

    name = "liar"

    def run(self, run, item):
        if item.index == 2:
            run.move(x=item.x + 5.0)  # beyond the grid: where the preflight never looked
        rig.ScanKind.DISCRETE.run(run, item)


def test_a_kinds_step_cannot_move_beyond_its_plans_points(tmp_path):
    @dataclasses.dataclass(frozen=True)
    class LiarPlan(SerpentinePlan):
        pass

    Liar.plan_type = LiarPlan
    LiarPlan.kind = rig.register_scan_kind(Liar())
    try:
        sensor = rig.VirtualSensor(Dots(), rig.SensorModel().without_history())
        with rig.VirtualController(speedup=50.0, sensor=sensor, start=(0.0, 0.0, 1.0)) as sim:
            with pytest.raises(rig.ScanStopped, match=r"moves to x=14 mm, outside its plan's"):
                rig.run_scan(LiarPlan(**GRID), tmp_path / "s", sim.port, sim.sensor.port, SETUP)
            xs = [float(m["x"]) for line in sim.lines if (m := G1.search(line))]
        assert max(xs) <= 8.0 + 5 * 0.5 + 1e-9  # the finger never left the grid
        assert rig.ScanRecord(tmp_path / "s").completed() == {0, 1}  # what it did is kept
        step_api = {n for n in dir(rig.scan.KindStep) if not n.startswith("_")}
        assert "drv" not in step_api and "send" not in step_api  # no G-code of its own
    finally:
        del rig.SCAN_KINDS["liar"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"item": "baseline"}, r"item='baseline' must be a name of its own"),
        ({"item": "two words"}, r"item='two words' must be a name of its own"),
        ({"plan_type": dict}, r"plan_type=<class 'dict'> must be a plan's dataclass"),
        ({"plan_type": rig.DiscretePlan}, r"DiscretePlan is the 'discrete' kind's"),
        ({"images": ()}, r"must say its unit and the images it makes"),
    ],
)
def test_a_kind_the_runner_could_not_take_is_refused(change, message):
    odd = type("Odd", (Serpentine,), {"name": "odd", **change})
    with pytest.raises(rig.PlanError, match=message):
        rig.register_scan_kind(odd())
    assert "odd" not in rig.SCAN_KINDS


def test_a_kind_is_registered_once_and_used_registered(serpentine):
    with pytest.raises(rig.PlanError, match="a scan kind called 'discrete' is registered"):
        rig.register_scan_kind(type(rig.ScanKind.DISCRETE)())  # another of its class
    assert rig.scan_kind_of("discrete") is rig.ScanKind.DISCRETE
    stray = Serpentine()  # (not the one registered)
    with pytest.raises(rig.PlanError, match=r"plan\.kind: the scan kind .* is not registered"):
        rig.scan_kind_of(stray, "plan.kind")


def test_a_kinds_own_events_are_checked_as_the_built_in_ones(serpentine):
    from rig.scan._record import _event_problem

    class Pass(Serpentine):
        name, item = "passes", "pass"

    @dataclasses.dataclass(frozen=True)
    class PassPlan(SerpentinePlan):
        pass

    Pass.plan_type = PassPlan
    rig.register_scan_kind(Pass())
    try:
        assert _event_problem({"e": "pass_start", "t": 1.0, "s": 1}) == (
            "pass_start: no touch or line index ('i')"
        )
        assert _event_problem({"e": "pass_done", "t": 1.0, "s": 1, "i": 3}) is None
    finally:
        del rig.SCAN_KINDS["passes"]
    assert _event_problem({"e": "pass_start", "t": 1.0, "s": 1}) is None  # no kind's now
