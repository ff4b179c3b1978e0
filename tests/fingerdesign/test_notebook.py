"""A notebook session, as a user would type it: plots into in-memory figures, concise
reprs, variants from plain mappings; matplotlib's global state left alone."""

import io
import tomllib
from pathlib import Path

import matplotlib
import numpy as np
import pytest

import fingerdesign as fd
import strainmodel as sm

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_notebook_session():
    before = (matplotlib.get_backend(), dict(matplotlib.rcParams))
    design = fd.load_design(EXAMPLES / "groove5.toml")
    assert repr(design) == "Design('groove5': rect groove 5 x 2 mm, 3 strips)"
    finger = fd.build(design)
    assert repr(finger) == "Finger('groove5', parts=['body', 'clamp_left', 'clamp_right'])"
    prof = fd.section(finger)
    ax = prof.plot()  # a new in-memory figure's axes
    x = np.linspace(-8, 8, 401)
    sw = sm.position_response(prof, sm.SphericalCap(1.5, 0.7), x, **fd.solver_kwargs(finger, prof))
    ax2 = sw.plot(color="k")
    assert ax2.figure is not ax.figure and ax.get_aspect() == 1.0
    xs, ys = ax2.lines[0].get_data()
    np.testing.assert_allclose(xs, x)
    np.testing.assert_allclose(ys, sw.strain)
    sw.plot(ax=ax2)  # onto the caller's axes
    assert len(ax2.lines) == 2
    png = io.BytesIO()
    ax2.figure.savefig(png, format="png")
    assert png.getvalue()[:4] == b"\x89PNG"
    # rich display: pictures where a picture says more, concise text otherwise
    assert sw._repr_png_()[:4] == prof._repr_png_()[:4] == b"\x89PNG"
    assert repr(sw).startswith("Sweep(401 positions, peak strain ")
    # the prediction: its picture is the predicted scan image, its HTML the summary
    pred = fd.predict(design.with_(scan={"nx": 20, "ny": 8}), finger=finger)
    ax3 = pred.plot(strip=1)
    np.testing.assert_allclose(ax3.images[0].get_array(), pred.image[1])
    assert pred._repr_html_().startswith('<section id="summary">')
    assert repr(pred).startswith("Prediction('groove5': peak strain ")
    assert pred.report().startswith("<!DOCTYPE html>")
    # variants from plain mappings, validated as a design file's tables are
    narrow = design.with_(groove={"width": 1.6}, scan={"nx": 12, "ny": 4})
    assert narrow.groove.width == 1.6 and narrow.groove.depth == 2.0 and narrow.scan.nx == 12
    with pytest.raises(fd.DesignError, match=r"groove.width=20 mm must be <"):
        design.with_(groove={"width": 20.0})
    assert fd.Design.from_dict(narrow.to_dict()) == narrow
    assert fd.Design.from_dict(tomllib.loads(narrow.to_toml())) == narrow
    assert (matplotlib.get_backend(), dict(matplotlib.rcParams)) == before


def test_the_commands_pipelines_run_from_a_script(tmp_path):
    """What `fingerdesign predict` runs, called as a function: the report written, the
    progress reported by stage (no bar, no printing)."""
    design = fd.load_design(EXAMPLES / "groove5.toml").with_(scan={"nx": 16, "ny": 5})
    seen = []
    summary = fd.predict_report(design, tmp_path / "r.html", progress=lambda *a: seen.append(a))
    assert (tmp_path / "r.html").read_text().startswith("<!DOCTYPE html>")
    assert summary["report"] == str(tmp_path / "r.html") and summary["peak_strain"] > 0
    assert {stage for stage, _, _ in seen} == {"scan image rows"}
    assert seen[-1][1] == seen[-1][2]  # it ends done
