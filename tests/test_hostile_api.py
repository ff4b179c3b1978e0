"""The hostile inputs of the API (not the files: tests/fingerdesign/test_hostile.py, and
the recordings: tests/rig): each refused before any work, naming the parameter, its
value, its unit and the limit; none a traceback of numpy's or a silent coercion."""

import numpy as np
import pytest

import fingerdesign as fd
import rig
import strainmodel as sm

GROOVE = sm.notch_profile(5.0, depth=2.0, margin=4.5)
PLATE = sm.Plate([(sm.SphericalCap(1.5, 0.7), 7.0)])

CASES = [
    # unbounded work
    (lambda: sm.solve(GROOVE, PLATE, 0.0, method="exact", tolerance=1e-300),
     sm.ParameterError, r"tolerance=.* needs 4.\d+e\+149 points, more than the limit of 10000000"),
    (lambda: sm.solve(GROOVE, PLATE, 0.0, method="exact", tolerance=1e-16),
     sm.ParameterError, r"needs .* points, more than the limit of 10000000"),
    (lambda: sm.solve(GROOVE, PLATE, 0.0, method="grid", grid_points=10**9),
     sm.ParameterError, r"grid_points=1000000000 is more than the limit of 1000000"),
    (lambda: rig.DiscretePlan(nx=10**9), rig.PlanError, r"nx=1000000000 is more than the limit"),
    (lambda: rig.DiscretePlan(pitch=1e-12), rig.PlanError, r"pitch=1e-12 mm is below 0.01 mm"),
    (lambda: rig.DAQLayout(nx=10**8, ny=10**8), rig.PlanError, r"daq.nx=100000000 is more than"),
    (lambda: fd.Scan(nx=10**9), fd.DesignError, r"scan.nx=1000000000 is more than the limit"),
    # not finite, not real, not of the right shape or type
    (lambda: sm.ghost_analysis(np.linspace(0, 1, 50), np.full(50, np.nan)),
     sm.ParameterError, r"^strain\[0\]=nan at x=0 mm: strains must be finite$"),
    (lambda: sm.Profile(np.array([0, 1, 2]) + 0j, [0, 1, 0]),
     sm.ParameterError, r"x must hold real numbers in mm, not complex128 values"),
    (lambda: sm.Profile(np.zeros((2, 2)), np.zeros((2, 2))),
     sm.ParameterError, r"x must be one-dimensional \(shape \(2, 2\) given\), in mm"),
    (lambda: sm.Profile(np.array(["0", "1"]), [0, 1]),
     sm.ParameterError, r"x must hold real numbers in mm, not str32 values"),
    (lambda: sm.Profile(np.array([False, True]), [0, 1]),
     sm.ParameterError, r"x must hold real numbers in mm, not bool values"),
    (lambda: sm.Semicircle(radius=True), sm.ParameterError, r"radius=True must be a number in mm"),
    (lambda: sm.sweep(GROOVE, PLATE, np.zeros((3, 3))),
     sm.ParameterError, r"shifts has shape \(3, 3\); give a 1-D sequence of positions in mm"),
    (lambda: fd.Scan(plate_origin=(float("nan"), 0.0)),
     fd.DesignError, r"scan.plate_origin\[0\]=nan mm must be finite"),
    (lambda: rig.DAQLayout(rate_hz=0), rig.PlanError, r"daq.rate_hz=0 Hz must be finite and > 0"),
    (lambda: sm.HeightMap(np.ones((3, 3), complex), 0.1),
     sm.ParameterError, r"height map: z must hold real heights in mm, not complex128 values"),
    (lambda: sm.HeightMap(np.ones((3, 3), bool), 0.1),
     sm.ParameterError, r"height map: z must hold real heights in mm, not bool values"),
    (lambda: sm.HeightMap([[1.0, 2.0], [3.0]], 0.1),
     sm.ParameterError, r"height map: z must be a 2-D array of heights in mm"),
    (lambda: rig.DAQLayout(origin=(True, 0.0)), rig.PlanError, r"daq.origin=True mm"),
    (lambda: rig.RigSetup(poll=3600.0), rig.PlanError, r"rig.poll=3600.0 s must be a number > 0"),
    # beyond ten metres: overflow in the geometry (a finger lifted 1e300 mm)
    (lambda: sm.solve(GROOVE, PLATE, 0.0, min_lift=1e300),
     sm.ParameterError, r"^min_lift=1e\+300 mm must be within \+/-10000 mm$"),
    (lambda: sm.FixedHeight(-1e300),
     sm.ParameterError, r"^FixedHeight.height=-1e\+300 mm must be within \+/-10000 mm$"),
    (lambda: sm.sweep(GROOVE, PLATE, [0.0, 1e300]),
     sm.ParameterError, r"^shift=1e\+300 mm must be within \+/-10000 mm$"),
    (lambda: sm.solve(GROOVE, PLATE, -2e4),
     sm.ParameterError, r"^shift=-20000 mm must be within \+/-10000 mm$"),
    # an image's grid: numpy's MemoryError, a bool taken for 1, NaN for zeros
    (lambda: _image(nx=10**7, ny=10**7),
     sm.ParameterError, r"^nx=10000000 must be a whole number of positions, 1 to 1000000$"),
    (lambda: _image(nx=2000, ny=2000),
     sm.ParameterError, r"nx=2000 by ny=2000 is 4000000 positions; an image has at most 1000000"),
    (lambda: _image(nx=True), sm.ParameterError, r"^nx=True must be a whole number of positions$"),
    (lambda: _image(ny=float("nan")), sm.ParameterError, r"^ny=nan must be a whole number of"),
    (lambda: _image(origin=(float("nan"), 0.0)),
     sm.ParameterError, r"^origin\[0\]=nan mm must be finite$"),
    (lambda: _image(origin=(0.0, 1e300)),
     sm.ParameterError, r"^origin\[1\]=1e\+300 mm must be within \+/-10000 mm$"),
    (lambda: _image(origin={1: 2, 3: 4}),
     sm.ParameterError, r"^origin=\{1: 2, 3: 4\} must be \(x, y\) in mm$"),
    (lambda: _image(nx=10**400), sm.ParameterError,
     r"^nx=\(an integer of 1329 bits\) must be a whole number of positions, 1 to 1000000$"),
    (lambda: sm.FixedHeight(10**400),
     sm.ParameterError, r"^FixedHeight.height=\(an integer of 1329 bits\) mm is beyond any"),
    (lambda: _image(strip_offsets=[True]),
     sm.ParameterError, r"^strip_offsets\[0\]=True must be a number in mm$"),
    (lambda: _image(strip_offsets=[0.0, 1e300]),
     sm.ParameterError, r"^strip_offsets\[1\]=1e\+300 mm must be within \+/-10000 mm$"),
    (lambda: _image(nx=20002),
     sm.ParameterError, r"^origin\[0\] \+ pitch \* \(nx - 1\)=10000\.5 mm must be within"),
    (lambda: _image(origin=3.0), sm.ParameterError, r"^origin=3.0 must be \(x, y\) in mm$"),
    (lambda: _image(strip_width=1.0, width_samples=10**9),
     sm.ParameterError, r"^width_samples=1000000000 must be a whole number of points, 1 to 64$"),
    (lambda: _image(strip_width=float("inf")),
     sm.ParameterError, r"^strip_width=inf mm must be finite$"),
    # a gauge of no length: strains of 1e299 (and the clamps' span a message about sampling)
    (lambda: sm.solve(GROOVE, PLATE, 0.0, gauge=1e-300),
     sm.ParameterError, r"^gauge=1e-300 mm must be at least 0.001 mm$"),
    (lambda: sm.solve(GROOVE, PLATE, 0.0, clamps=(0.0, 1e-300)),
     sm.ParameterError, r"^clamps=\(0, 1e-300\) mm are 1e-300 mm apart, the gauge when none is "
     r"given: it must be at least 0.001 mm$"),
    (lambda: sm.solve_sheet(sm.Footprint(((-1.0, 1.0, GROOVE),)), sm.BraillePlate("a"),
                            (0.0, 0.0), [0.0], gauge=1e-9),
     sm.ParameterError, r"^gauge=1e-09 mm must be at least 0.001 mm$"),
]  # fmt: skip


def _image(origin=(0.0, 0.0), nx=3, ny=1, strip_offsets=(0.0,), **kw):
    return sm.predict_image(GROOVE, sm.BraillePlate("a"), origin, 0.5, nx, ny, strip_offsets, **kw)


@pytest.mark.parametrize(("call", "error", "match"), CASES, ids=[c[2][:40] for c in CASES])
def test_a_hostile_argument_is_refused_naming_it(call, error, match):
    with pytest.raises(error, match=match) as err:
        call()
    assert "\n" not in str(err.value) and isinstance(err.value, ValueError)
