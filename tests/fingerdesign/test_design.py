"""Designs: presets load, variants work, bad designs are refused before any CAD."""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import fingerdesign as fd
import rig
from tests.rig.test_kinds import Serpentine, SerpentinePlan

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PRESETS = ["groove5", "insert16", "printed_groove", "bump"]


@pytest.mark.parametrize("name", PRESETS)
def test_presets_load(name):
    d = fd.load_design(EXAMPLES / f"{name}.toml")
    assert d.name == name
    assert d.finger.width > 0


def test_preset_values():
    g5 = fd.load_design(EXAMPLES / "groove5.toml")
    assert g5.groove == fd.Groove(fd.GrooveShape.RECT, 5.0, 2.0)
    assert g5.membrane.strip_offsets == (-2.0, 0.0, 2.0)
    assert g5.scan.nx == 66 and g5.scan.ny == 25 and g5.scan.origin == (0.0, 0.0)
    import rig

    assert fd.ScanKind is rig.ScanKind and g5.scan.kind is rig.ScanKind.DISCRETE  # one kind
    ins = fd.load_design(EXAMPLES / "insert16.toml")
    assert ins.insert.groove_width == 1.6 and ins.insert.recess == 0.2
    bump = fd.load_design(EXAMPLES / "bump.toml")
    assert bump.bumps[0].diameter_x == bump.bumps[0].diameter_y == 1.5


def test_the_membrane_model_and_the_rigs_give_are_read():
    d = fd.Design(
        membrane=fd.Membrane(thickness=0.3, pretension=0.03), scan=fd.Scan(compliance=0.2)
    )
    kw = fd.solver_kwargs(d)
    assert kw["thickness"] == 0.3 and kw["pretension"] == 0.03
    assert "thickness" not in fd.solver_kwargs(fd.Design())  # the taut string by default
    from fingerdesign._depths import placement_for

    p = placement_for(d)
    assert p.compliance == 0.2
    assert p.height == pytest.approx(0.7 + 0.3 - d.scan.touch_depth)


def test_variants_are_revalidated():
    d = fd.Design(groove=fd.Groove(width=5.0, depth=2.0))
    assert d.with_(groove=fd.Groove(width=3.0)).groove.width == 3.0
    with pytest.raises(fd.DesignError, match=r"groove\.depth=12 mm must be < finger\.height"):
        d.with_(groove=fd.Groove(depth=12.0))


def write(tmp_path, text):
    p = tmp_path / "d.toml"
    p.write_text(textwrap.dedent(text))
    return p


BAD = [
    ("[membrane]\nthickness = -0.2", r"membrane.thickness=-0.2 mm must be >= 0"),
    ("[membrane]\npretension = -0.01", r"membrane.pretension=-0.01 \(strain\) must be >= 0"),
    ("[membrane]\npretension = 1e300", r"membrane.pretension=1e\+300 \(strain\) must be at"),
    (
        "[membrane]\ntension_ratio = 1e23",
        r"membrane.tension_ratio=1e\+23 \(T_y / T_x\) must be at most 1000",
    ),
    ("[scan]\ncompliance = 1.5", r"scan.compliance=1.5 \(share\) must lie in 0..1"),
    ("[scan]\ncompliance = true", r"scan.compliance=True must be a number in \(share\)"),
    (
        "[finger]\nwidth = 14.0\n[groove]\nwidth = 16.0",
        r"groove.width=16 mm must be < finger.width - 2 \* finger.edge_radius=12 mm",
    ),
    ("[groove]\nwidth = 5.0\ndepth = 10.0", r"groove.depth=10 mm must be < finger.height=10 mm"),
    ("[groove]\nwidth = 5.0\n[insert]\nclearance = 0.0", r"insert.clearance=0 mm must be > 0"),
    ("[groove]\nwidth = 5.0\n[insert]\nclearance = -0.1", r"insert.clearance=-0.1 mm must be > 0"),
    (
        "[groove]\nwidth = 5.0\n[insert]\ngroove_width = 6.0",
        r"insert.groove_width=6 mm must be < groove.width - 2 \* insert.clearance=4.8 mm",
    ),
    (
        "[groove]\nwidth = 5.0\ndepth = 2.0\n[insert]\nrecess = 2.5",
        r"insert.recess=2.5 mm must be < groove.depth=2 mm",
    ),
    (
        "[groove]\nwidth = 5.0\ndepth = 2.0\n[insert]\nrecess = -2.0",
        r"insert.recess=-2 mm must be > -groove.depth=-2 mm \(a proud insert",
    ),
    ("[groove]\nwidth = 5.0\n[insert]\nrecess = nan", r"insert.recess=nan mm must be finite"),
    ("[groove]\nwidth = 5.0\n[insert]\ntilt = 50", r"insert.tilt=50 deg must lie strictly"),
    (
        "[groove]\nwidth = 5.0\n[insert]\ntilt = 1\nprofile = [[-3, 0], [3, 0]]",
        r"insert.tilt=1 deg and insert.profile: give one",
    ),
    (
        "[groove]\nwidth = 5.0\n[insert]\nprofile = [[-2, 0], [3, 0]]",
        r"insert.profile runs over x=-2..3 mm; it must cover the insert's width, -2.4..2.4 mm",
    ),
    (
        "[groove]\nwidth = 5.0\n[insert]\nprofile = [[-3, 0], [1, 0], [0, 0], [3, 0]]",
        r"insert.profile\[2\]: x=0 mm must be > the point before's 1 mm",
    ),
    ("[groove]\nwidth = 5.0\n[insert]\nprofile = [[-3, 0]]", r"insert.profile needs at least two"),
    ("[groove]\nwidth = 5.0\n[insert]\nprofile = [[-3, 0, 1], [3, 0]]", r"insert.profile\[0\]="),
    ('[groove]\nwidth = 5.0\n[insert]\nprofile = [[-3, "a"], [3, 0]]', r"must be a number"),
    (
        '[groove]\nwidth = 5.0\n[insert]\nprofile = "flat"',
        r"insert.profile '.*flat' does not exist",
    ),
    ("[groove]\nwidth = 5.0\n[insert]\nprofile = 3", r"insert.profile=3 must be a list"),
    (
        "[groove]\nwidth = 5.0\n[insert]\ncrown_radius = 2.4",
        r"insert.crown_radius=2.4 mm must be more than half the insert's width, 2.4 mm",
    ),
    (
        "[groove]\nwidth = 5.0\n[insert]\ncrown_radius = 6\ntilt = 1",
        r"insert.tilt=1 deg and insert.crown_radius=6 mm: give one",
    ),
    ("[groove]\nwidth = 5.0\n[insert]\ncrown_radius = inf", r"insert.crown_radius=inf mm must be"),
    ("[target]\ndepths = [0.3, 900.0]", r"target.depths\[1\]=900 mm must be <= 10 mm"),
    (
        '[model]\nlevel = "sheet"',
        r"model.level='sheet' must be one of: auto, taut, thick, elastic \(the sheet is the "
        r"image's: model.image = 'sheet'\)",
    ),
    ("[model]\ntolerance = 0.5", r"model.tolerance=0.5 \(strain\) must lie in 1e-09..0.1"),
    ('[model]\nlevel = "elastic"', r"model.level='elastic' needs membrane.thickness > 0 mm"),
    (
        '[membrane]\nthickness = 0.3\n[model]\nlevel = "elastic"',
        r"model.level='elastic' needs membrane.pretension > 0",
    ),
    (  # a hollow face deeper than the groove
        "[groove]\nwidth = 5.0\ndepth = 1.0\n[insert]\ncrown_radius = -2.5",
        r"insert.crown_radius=-2.5 mm: the insert's face reaches",
    ),
    (
        "[groove]\nwidth = 5.0\ndepth = 2.0\n[insert]\nprofile = [[-3, 0], [3, 2.5]]",
        r"the insert's face reaches z=0.25..2.25 mm; it must stay above -groove.depth",
    ),
    (
        "[groove]\nwidth = 5.0\ndepth = 2.0\n[insert]\ntilt = 40",
        r"insert.tilt=40 deg: the insert's face reaches",
    ),
    (  # a spike inside the insert's own groove (its floor at 1.5 mm)
        "[groove]\nwidth = 5.0\ndepth = 2.0\n[insert]\n"
        "profile = [[-3, 0], [-0.1, 0], [0, 1.9], [0.1, 0], [3, 0]]",
        r"insert.profile: the insert's face under its own groove reaches z=1.9 mm; it must",
    ),
    (  # a sliver: the face a nanometre under the groove's ceiling
        "[groove]\nwidth = 5.0\ndepth = 2.0\n[insert]\n"
        "profile = [[-3, 0], [1, 0], [1.5, 1.999999999], [2, 0], [3, 0]]",
        r"0.01 mm or more below groove.depth=2 mm \(the insert as thick as it prints\)",
    ),
    (
        "[groove]\nwidth = 5.0\n[insert]\nprofile = ["
        + ", ".join(f"[{-3 + 6 * k / 500:.6f}, 0]" for k in range(501))
        + "]",
        r"insert.profile has 501 points; at most 500 are taken \(resample the trace",
    ),
    ("[insert]\ngroove_width = 1.6", r"\[insert\] needs a \[groove\] with shape = 'rect'"),
    ("[finger]\nedge_radius = 7.0", r"finger.edge_radius=7 mm is too large for its edge"),
    ("[finger]\nheight = -1", r"finger.height=-1 mm must be > 0"),
    ("[finger]\nwidth = 'wide'", r"finger.width='wide' must be a number in mm"),
    ("[groove]\nshape = 'square'", r"groove.shape='square' must be one of rect \| v \| round"),
    ("[groove]\nwidht = 5.0", r"\[groove\]: unknown key 'widht'"),
    ("[grove]\nwidth = 5.0", r"unknown table \[grove\]"),
    ("[bump]\nshape = 'oval'\nheight = 0.5", r"bump.shape='oval' needs bump.diameter_x"),
    ("[bump]\ndiameter = 1.0\nheight = 0.8", r"bump.height=0.8 mm must be <= half"),
    ("[groove]\nwidth = 5.0\n[bump]\nx = 1.0", r"bump.x=1 mm overlaps the 5 mm groove"),
    ("[[bump]]\nx = 3.0\n[[bump]]\nx = 6.5", r"bump\[1\].x=6.5 mm: a 1.5 mm wide bump must stay"),
    ("[membrane]\nstrips = 12", r"12 strips at 2 mm pitch span 23 mm, more than finger.length"),
    ("[membrane]\nstrips = 0", r"membrane.strips=0 must be a whole number >= 1"),
    ("[scan]\npitch = 0", r"scan.pitch=0 mm must be > 0"),
    ("[scan]\nkind = 'spiral'", r"scan.kind='spiral' must be one of discrete \| continuous"),
    (
        "[finger]\nmount_hole_depth = 9.0\n[groove]\nwidth = 5.0",
        r"finger.mount_hole_depth=9 mm must be < finger.height - groove.depth=8 mm",
    ),
    ("[finger\nwidth = 1", r"is not valid TOML"),
    (
        "[groove]\nwidth = 1.0\n[insert]\nclearance = 0.6\ngroove_width = 0.3",
        r"insert.clearance=0.6 mm leaves no room for the insert: 2 \* insert.clearance must",
    ),
    ("[finger]\nedge_radius = 1e-9", r"finger.edge_radius=1e-09 mm must be 0 or lie in 0.01..1000"),
    ("[membrane]\nthickness = 1e30", r"membrane.thickness=1e\+30 mm must be at most 1000 mm"),
    (
        "[finger]\nmount_hole_diameter = 3.2\nmount_hole_spacing = 3.0",
        r"finger.mount_hole_spacing=3 mm must be 0 \(one hole\) or >= finger.mount_hole_diameter",
    ),
]


@pytest.mark.parametrize(("text", "match"), BAD)
def test_bad_designs_are_refused_naming_field_value_and_unit(tmp_path, text, match):
    with pytest.raises(fd.DesignError, match=match) as info:
        fd.load_design(write(tmp_path, text))
    assert isinstance(info.value, ValueError)
    assert "d.toml" in str(info.value)


def test_missing_file_is_a_design_error(tmp_path):
    with pytest.raises(fd.DesignError, match=r"design file '.*nope.toml' does not exist"):
        fd.load_design(tmp_path / "nope.toml")


def test_bad_designs_are_refused_before_any_cad(tmp_path):
    p = write(tmp_path, "[groove]\nwidth = 30.0\n")
    code = textwrap.dedent(
        f"""
        import sys
        import fingerdesign as fd
        try:
            fd.build(fd.load_design({str(p)!r}))
        except fd.DesignError as e:
            print("refused" if "build123d" not in sys.modules else "cad ran")
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "refused"


def test_an_absurd_value_is_echoed_short(tmp_path):
    """A 1 MB string where a number belongs: the line names it, shortened."""
    for key in ("tilt", "profile", "crown_radius"):
        p = tmp_path / f"{key}.toml"
        p.write_text(f'[groove]\nwidth = 5.0\n[insert]\n{key} = "{"A" * 1_000_000}"\n')
        with pytest.raises(fd.DesignError, match=f"insert.{key}=") as info:
            fd.load_design(p)
        assert len(str(info.value)) < 300


@pytest.mark.parametrize(
    ("csv", "match"),
    [
        (
            "x,dz\n-3,0\n0,abc\n3,0\n",
            r"face.csv' line 3: '0,abc' is not two numbers \(x, dz in mm\)",
        ),
        ("-3,0,1\n3,0,1\n", r"line 1: '-3,0,1' has 3 columns; two are read"),
        ("-3,0\n", r"face.csv': 1 points of x, dz \(mm\); a face needs two or more"),
        (  # a trace too long to keep, out of order: said with its line
            "".join(f"{-3 + 6 * k / 999:.6f},0\n" for k in range(1000)) + "2.0,0\n",
            r"line 1001: x=2 mm must be > the line before's 3 mm",
        ),
        (  # a noisy trace: 500 points cannot hold it within 0.01 mm
            "".join(f"{-3 + 6 * k / 4999:.6f},{0.03 * (k % 2):.3f}\n" for k in range(5000)),
            r"5000 points cannot be kept to 500 within 0.01 mm of the trace",
        ),
        ("", r"face.csv': 0 points of x, dz \(mm\)"),
        ("-3,0 # a note\n3,0\n", r"line 1: '-3,0 # a note' is not two numbers"),
        ("-3,0\n3_0,0\n", r"line 2: '3_0,0' is not two numbers"),
        ("-3,0\n\u0663,0\n", r"line 2: .* is not two numbers"),  # an Arabic-Indic digit
        ("-3,0\n3,1e999\n", r"line 2: '3,1e999' is not finite"),
        ("-3,0\n3,0\n1,0\n", r"line 3: x=1 mm must be > the line before's 3 mm"),
        ("x,dz\n", r"face.csv': 0 points"),
    ],
)
def test_a_measured_faces_csv_is_read_or_refused_by_line(tmp_path, csv, match):
    (tmp_path / "face.csv").write_text(csv)
    p = write(tmp_path, '[groove]\nwidth = 5.0\n[insert]\nprofile = "face.csv"\n')
    with pytest.raises(fd.DesignError, match=match):
        fd.load_design(p)


def test_a_profilometer_trace_is_read_relative_to_the_design_and_simplified(tmp_path):
    """Five thousand points of a 6 mm arc (1.2 um apart), a header and a comment: at most
    500 kept, every one of the trace within a micrometre of the kept polyline; the file is
    found beside the design wherever the design is loaded from."""
    r = 6.0
    x = np.linspace(-2.5, 2.5, 5001)
    dz = r - np.sqrt(r * r - x * x)
    body = "# a profilometer export\nx_mm;dz_mm\n" + "".join(
        f"{a:.6f};{b:.7f}\n" for a, b in zip(x, dz, strict=True)
    )
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "face.csv").write_text(body)
    p = tmp_path / "sub" / "d.toml"
    p.write_text('[groove]\nwidth = 5.0\n[insert]\nprofile = "face.csv"\n')
    d = fd.load_design(p)
    kept = np.array(d.insert.profile)
    assert 2 <= len(kept) <= 500
    assert np.abs(np.interp(x, kept[:, 0], kept[:, 1]) - dz).max() < 1e-3
    assert fd.read_face(tmp_path / "sub" / "face.csv") == [list(pt) for pt in d.insert.profile]
    # a short list is kept as given (no simplifying below the limit)
    (tmp_path / "short.csv").write_text("-3\t0\n0 0.1\n3,0\n")
    assert fd.read_face(tmp_path / "short.csv") == [[-3.0, 0.0], [0.0, 0.1], [3.0, 0.0]]


def test_a_faces_file_that_is_not_one_is_refused_without_reading_it(tmp_path):
    """A FIFO (which would block), a directory, a file too large, a NUL in the name, an
    empty name: one line each, nothing read."""
    import os

    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "dir").mkdir()
    with open(tmp_path / "big.csv", "wb") as f:
        f.truncate(30_000_000)  # sparse: no time to write
    cases = {
        "fifo": r"insert.profile '.*fifo' is a FIFO \(a named pipe\), not a regular file",
        "dir": r"insert.profile '.*dir' is a directory, not a regular file",
        "big.csv": r"is 28.6 MiB, more than such a file may be \(20 MiB\)",
        "a\\u0000b.csv": r"not a usable file name",
        "": r"insert.profile='' must name a CSV file",
    }
    for name, match in cases.items():
        p = write(tmp_path, f'[groove]\nwidth = 5.0\n[insert]\nprofile = "{name}"\n')
        with pytest.raises(fd.DesignError, match=match):
            fd.load_design(p)


def test_a_crowns_radius_is_kept_to_what_prints_and_its_sag_exact():
    """Radii beyond 1000 mm are refused (flat to the print); within, the face's sag and
    the area between face and ceiling are those of the arc to rounding, even where
    r >> x (no cancellation)."""
    with pytest.raises(fd.DesignError, match=r"insert.crown_radius=1e\+09 mm must lie within"):
        fd.Insert(crown_radius=1e9)
    with pytest.raises(fd.DesignError, match=r"insert.crown_radius=10000.*0000 mm must be finite"):
        fd.Insert(crown_radius=10**400)
    ins = fd.Insert(crown_radius=1000.0)
    x = 2.4
    assert float(ins.face(x)) == pytest.approx(
        x * x / (2 * 1000.0) + x**4 / (8 * 1000.0**3), rel=1e-12
    )
    sag_area = 2 * x**3 / (6 * 1000.0)  # the integral of x^2 / 2r, and its next term
    sag_area += 2 * x**5 / (40 * 1000.0**3)
    assert ins.face_area(-x, x, 2.0) == pytest.approx(2 * x * 2.0 - sag_area, abs=1e-12)
    with pytest.raises(fd.DesignError, match=r"needs a radius of 2.4 mm or more"):
        fd.Insert(crown_radius=1.0).face_area(-2.4, 2.4, 2.0)


def test_the_model_table_reaches_the_solver_and_round_trips(tmp_path):
    """[model] level and tolerance go to every sweep (solver_kwargs), and back to a file;
    fd.predict's tolerance= stands in for the file's."""
    p = write(
        tmp_path,
        "[groove]\nwidth = 5.0\n[membrane]\nthickness = 0.3\npretension = 0.03\n"
        '[model]\nlevel = "thick"\ntolerance = 1e-4\n',
    )
    d = fd.load_design(p)
    kw = fd.solver_kwargs(d)
    assert kw["level"] == "thick" and kw["tolerance"] == 1e-4
    assert "level" not in fd.solver_kwargs(fd.Design()) and "tolerance" not in fd.solver_kwargs(
        fd.Design()
    )
    again = fd.Design.from_dict(__import__("tomllib").loads(fd.design_to_toml(d)))
    assert again.model == d.model
    quick = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 3, "ny": 2})
    pred = fd.predict(quick, tolerance=1e-3)
    assert pred.kwargs["tolerance"] == 1e-3 and pred.design.model.tolerance == 1e-3


@pytest.fixture
def serpentine():
    """The toy scan kind of tests/rig/test_kinds.py, registered for the test."""
    kind = rig.register_scan_kind(Serpentine())
    SerpentinePlan.kind = kind
    try:
        yield kind
    finally:
        del rig.SCAN_KINDS["serpentine"]


def test_a_design_file_names_a_registered_kind(serpentine):
    design = fd.Design(scan=fd.Scan(kind="serpentine", nx=4, ny=2))
    assert design.scan.kind is serpentine
    plan = fd.plan_for(design, rig.RigSetup())
    assert isinstance(plan, SerpentinePlan) and plan.count == 8
    with pytest.raises(fd.DesignError, match=r"scan.kind='spiral' must be one of .*serpentine"):
        fd.Scan(kind="spiral")
