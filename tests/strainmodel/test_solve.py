"""solve / sweep: inputs, results, and scenes beyond the notch."""

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import strainmodel as sm

CAP = sm.SphericalCap(1.5, 0.7)
NOTCH = sm.notch_profile(5.0)
ONE_DOT = sm.Plate([(CAP, 2.0)])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"shift": math.nan}, r"shift=nan mm must be finite"),
        ({"clamps": (1.0, 1.0)}, r"clamps=\(1, 1\) mm must be finite and increasing"),
        ({"clamps": (-5.0, 4.0)}, r"clamps=\(-5, 4\) mm must lie on the finger, x=-3..8 mm"),
        ({"clamps": (0.0,)}, r"clamps=\(0.0,\) must be two x positions in mm"),
        ({"gauge": 0.0}, r"gauge=0 mm must be finite and > 0"),
        ({"gauge": -2.0}, r"gauge=-2 mm"),
        ({"gauge": 1e300}, r"gauge=1e\+300 mm must be at most 10000 mm"),
        ({"thickness": 1e300}, r"thickness=1e\+300 mm must be at most 10000 mm"),
        ({"pretension": 1e300}, r"pretension=1e\+300 \(strain\) must be at most 10 \(a"),
        ({"min_lift": math.inf}, r"min_lift=inf mm must be finite"),
        ({"tolerance": -1e-6}, r"tolerance=-1e-06 \(strain\) must be finite and > 0"),
        ({"method": "grid", "grid_points": 3}, r"grid_points=3 must be a whole number >= 5"),
        ({"method": "newton"}, r"method='newton' is not one of: auto, closed_form"),
    ],
)
def test_bad_input_names_parameter_value_and_unit(kwargs, match):
    with pytest.raises(sm.ParameterError, match=match) as info:
        sm.solve(NOTCH, ONE_DOT, **kwargs)
    assert isinstance(info.value, ValueError)


def test_a_surface_that_does_not_cover_the_finger_is_refused():
    short = sm.Profile([-2.0, 2.0], [0.0, 0.0], "surface")
    with pytest.raises(sm.ParameterError, match=r"surface spans x=-2..2 mm but the finger reaches"):
        sm.solve(NOTCH, short)
    with pytest.raises(sm.ParameterError, match=r"finger reaches x=-3..18 mm"):
        sm.sweep(NOTCH, sm.Profile([-3.0, 12.0], [0.0, 0.0]), [0.0, 10.0])


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ("finger", r"finger='finger' must be a strainmodel.Profile"),
        ("surface", r"surface=.* must be a strainmodel.Profile or Plate"),
    ],
)
def test_wrong_types_are_refused(bad, match):
    args = {"finger": NOTCH, "surface": ONE_DOT}
    args[bad] = bad
    with pytest.raises(sm.ParameterError, match=match):
        sm.solve(args["finger"], args["surface"])


def test_empty_or_bad_shifts_are_refused():
    with pytest.raises(sm.ParameterError, match=r"shifts is empty"):
        sm.sweep(NOTCH, ONE_DOT, [])
    with pytest.raises(sm.ParameterError, match=r"shift=inf mm"):
        sm.sweep(NOTCH, ONE_DOT, [0.0, math.inf])
    with pytest.raises(sm.ParameterError, match=r"shifts=.* must be numbers in mm"):
        sm.sweep(NOTCH, ONE_DOT, ["left"])


def test_solution_carries_membrane_contacts_and_method():
    r = sm.solve(NOTCH, ONE_DOT, 0.0)
    assert r.method is sm.Method.CLOSED_FORM and r.error_bound <= 1e-12
    assert r.membrane.x[0] == -3.0 and r.membrane.x[-1] == 8.0
    assert r.rest_length == pytest.approx(11.0)
    assert r.gauge == 11.0 and r.strain == pytest.approx(r.elongation / 11.0)
    # Held by the finger (and lying on the plate) along both margins, on the dot in
    # the notch, and free in between.
    assert r.supports == ((-3.0, 0.0), (5.0, 8.0))
    margin_l, (c0, c1), margin_r = r.contacts
    assert margin_l == (-3.0, 0.0) and margin_r == (5.0, 8.0)
    assert 1.25 < c0 < 2.0 < c1 < 2.75
    assert r.free_spans == ((0.0, c0), (c1, 5.0))


def test_sweep_solution_matches_its_arrays():
    sw = sm.sweep(NOTCH, ONE_DOT, np.linspace(-1, 3, 21))
    for i in (0, 7, 15):
        s = sw.solution(i)
        assert s.method.value == sw.methods[i]
        assert s.strain == pytest.approx(sw.strain[i], abs=1e-12)
    assert sum(sw.method_counts.values()) == 21


def test_auto_skips_positions_with_nothing_in_reach():
    sw = sm.sweep(NOTCH, ONE_DOT, np.linspace(-30, 30, 61))
    assert sw.method_counts["none"] > 40
    assert np.all(sw.strain[sw.methods == "none"] == 0.0)
    assert sw.method_counts["closed_form"] > 0


def test_auto_uses_the_exact_solver_for_two_dots_and_profiles():
    two = sm.Plate([(CAP, 0.0), (CAP, 2.4)])
    sw = sm.sweep(NOTCH, two, [-1.5, -1.0])
    assert set(sw.methods) == {"exact"}
    prof = two.profile(-10, 10, 1e-5)
    one = sm.solve(NOTCH, prof, -1.0)
    assert one.method is sm.Method.EXACT
    assert one.strain == pytest.approx(sw.strain[1], abs=1e-5)


def bump_finger(height=0.5, diameter=1.5, width=14.0):
    x = np.linspace(-diameter / 2, diameter / 2, 61)
    z = -height * np.sqrt(np.maximum(1 - (2 * x / diameter) ** 2, 0.0))
    return sm.Profile(np.r_[-width / 2, x, width / 2], np.r_[0.0, z, 0.0], "finger")


def test_bump_finger_gives_no_strain_on_a_flat_plate():
    finger = bump_finger()
    r = sm.solve(finger, sm.Plate([]), 0.0)
    assert r.strain == 0.0 and r.lift == pytest.approx(0.5)
    flat = sm.Profile([-20.0, 20.0], [0.0, 0.0])
    e = sm.sweep(finger, flat, np.linspace(-3, 3, 7))
    assert np.all(e.strain < 1e-12)


def test_bump_finger_responds_to_a_dot_beside_the_bump():
    finger = bump_finger()
    u = np.linspace(-6, 6, 121)
    sw = sm.sweep(finger, sm.Plate([(CAP, 0.0)]), u)
    assert sw.strain.max() > 1e-3
    check = [
        sm.solve(finger, sm.Plate([(CAP, 0.0)]), x, method="grid", grid_points=801) for x in u[::20]
    ]
    for x, g in zip(sw.strain[::20], check, strict=True):
        assert abs(x - g.strain) <= g.error_bound + 1e-9


def rounded_notch(width=5.0, depth=2.0, half=7.0, r=1.0):
    """A notch finger with rounded outer edges, clamped on its sides (as CAD gives it)."""
    t = np.linspace(np.pi, 1.5 * np.pi, 40)
    ex, ez = -half + r + r * np.cos(t), r + r * np.sin(t)
    x = np.r_[ex, -width / 2, -width / 2, width / 2, width / 2, -ex[::-1]]
    z = np.r_[ez, 0, depth, depth, 0, ez[::-1]]
    return sm.Profile(x, z, "finger")


def test_rounded_edges_and_margins_pin_the_membrane():
    """The membrane lies on the finger's lowest flats whatever the surface: the sweep
    solves the groove alone there, and agrees with the funnel over the whole finger."""
    finger = rounded_notch()
    plate = sm.Plate([(CAP, 0.0)])
    # exact: auto would answer the notch in closed form, which needs the same pinning
    sw = sm.sweep(finger, plate, np.linspace(-7, 7, 141), gauge=5.0, method="exact")
    pieces = sw._scene.pieces
    assert [p[:2] for p in pieces if not (p[2] or p[3])] == [(-2.5, 2.5)]
    one = [
        sm.solve(finger, plate, u, gauge=5.0, method="exact").strain
        for u in np.linspace(-7, 7, 141)[::7]
    ]
    np.testing.assert_allclose(sw.strain[::7], one, atol=1e-7)


@pytest.mark.parametrize(
    "finger",
    [
        sm.Profile([-4, 0, 1.5, 3, 7], [0, 0, 1.2, 0, 0], "v groove"),
        sm.Profile(
            [-4, -1, -1, -0.9, -0.9, 0.9, 0.9, 1, 1, 4],
            [0, 0, 1, 1, 0.05, 0.05, 1, 1, 0, 0],
            "insert with a recess",
        ),
        sm.notch_profile(2.0, depth=0.2),
        rounded_notch(),
        bump_finger(),
    ],
)
def test_sweep_matches_the_funnel_on_other_fingers(finger):
    plate = sm.Plate([(CAP, 0.0), (sm.Semicircle(0.4), 2.0)])
    u = np.linspace(-6, 6, 61)
    sw = sm.sweep(finger, plate, u, method="exact", tolerance=1e-6)
    one = np.array([sm.solve(finger, plate, x, method="exact", tolerance=1e-6).strain for x in u])
    assert np.all(np.abs(sw.strain - one) <= 2 * sw.error_bound + 1e-11)
    assert sw.strain.max() > 0


def test_strainmodel_works_without_build123d():
    code = textwrap.dedent(
        """
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("build123d", "OCP", "trimesh", "serial"):
                    raise ImportError("blocked: " + name)
        sys.meta_path.insert(0, Block())
        import strainmodel as sm
        r = sm.solve(sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 1.0)]),
                     clamps=(0, 5), gauge=5)
        assert abs(r.strain - 0.06367) < 1e-5, r.strain
        assert not any(m.split(".")[0] in ("build123d", "OCP") for m in sys.modules)
        print("ok")
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


@pytest.mark.parametrize("u", [-5e-324, 5e-324, -1e-15, 0.0])
@pytest.mark.parametrize("feature", [sm.Semicircle(0.5), sm.Triangle(0.5, 0.5)])
def test_regression_a_clamp_a_hair_from_a_surface_vertex(feature, u):
    """Found by Hypothesis: with the notch corner 5e-324 mm from the feature's foot, the
    hull's slope test underflowed and the sweep saw a straight membrane."""
    plate = sm.Plate([(feature, 0.5)])  # the feature fills the 1 mm notch exactly
    finger = sm.notch_profile(1.0, depth=1.0)
    sw = sm.sweep(finger, plate, [u], method="exact", tolerance=1e-5)
    one = sm.solve(finger, plate, u, method="exact", tolerance=1e-5)
    assert one.strain > 0.05
    assert sw.strain[0] == pytest.approx(one.strain, abs=sw.error_bound[0] + one.error_bound)


def test_a_sweeps_plot_and_repr_put_the_feature_where_it_is():
    """With the dot at x = 2 on the plate, the plotted position is where the dot is under
    the finger (2 - shift): the same curve position_response gives in finger coordinates,
    its ghost peaks 0.75 mm inside the notch's walls at 0 and 5."""
    finger, dot = sm.notch_profile(5.0), sm.SphericalCap(1.5, 0.7)
    kw = dict(clamps=(0, 5), gauge=5)
    sw = sm.sweep(finger, sm.Plate([(dot, 2.0)]), np.linspace(-4, 4, 801), **kw)
    line = sw.plot().lines[0]
    x, strain = line.get_xdata(), line.get_ydata()
    assert np.allclose(x, 2.0 - sw.shifts)
    ref = sm.position_response(finger, dot, x[::-1], **kw)
    assert np.allclose(strain[::-1], ref.strain, atol=1e-12)
    left, right = x < 2.5, x >= 2.5
    peaks = [float(x[m][np.argmax(strain[m])]) for m in (left, right)]
    assert peaks == pytest.approx([0.75, 4.25], abs=0.02)
    assert f"the feature at x = {x[np.argmax(strain)]:.4g} mm" in repr(sw)
    # a surface that is not one feature: the axis is the shift, as plotted
    two = sm.sweep(finger, sm.Plate([(dot, 2.0), (dot, 9.0)]), np.linspace(-4, 4, 81), **kw)
    ax = two.plot()
    assert ax.get_xlabel() == "finger shift (mm)"
    assert np.allclose(ax.lines[0].get_xdata(), two.shifts)
    assert "with shift " in repr(two)
