"""A design's scan image at the sheet level ([model] image = "sheet")."""

import numpy as np
import pytest

import fingerdesign as fd


def test_a_design_predicts_its_image_at_the_sheet_level():
    base = fd.load_design(fd.example("quickscan.toml")).with_(scan={"nx": 3, "ny": 1})
    sheet = base.with_(model={"image": "sheet"})
    strips = fd.predict(base)
    pred = fd.predict(sheet)
    row = next(r for r in pred.methods if r["analysis"].startswith("scan image"))
    assert row["levels"] == {"sheet": pred.image.size}
    assert row["max_error_bound"] <= 1e-3
    # at tension ratio 0 the sheet is the strips (here within its bound and the strips'
    # Gauss-Legendre average over the width)
    assert np.abs(pred.image - strips.image).max() <= row["max_error_bound"] + 2e-4
    coupled = fd.predict(sheet.with_(membrane={"tension_ratio": 1.0}))
    assert not np.allclose(coupled.image, pred.image)
    # image = "auto" (the default): the strips at ratio 0, the sheet where it matters
    assert base.model.image == "auto"
    auto = fd.predict(base.with_(membrane={"tension_ratio": 1.0}))
    row = next(r for r in auto.methods if r["analysis"].startswith("scan image"))
    assert sum(row["levels"].values()) == auto.image.size
    solved = row["levels"].get("sheet", 0)
    assert solved > 0 and row["max_error_bound"] <= 1e-3
    assert np.abs(auto.image - coupled.image).max() <= 1e-3 + 2e-4


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"model": {"image": "plate"}}, "model.image='plate' must be one of: auto, strips, sheet"),
        ({"membrane": {"tension_ratio": -0.5}}, r"membrane.tension_ratio=-0.5 \(T_y / T_x\)"),
        (
            {"model": {"image": "sheet"}, "membrane": {"thickness": 0.3}},
            "model.image='sheet' has no thickness yet: membrane.thickness=0.3 mm",
        ),
        (
            {"membrane": {"thickness": 0.3, "tension_ratio": 1.0}},
            r"membrane.tension_ratio=1 \(T_y / T_x\) asks for the sheet, which has no thickness",
        ),
    ],
)
def test_sheet_settings_are_checked(change, match):
    with pytest.raises(fd.DesignError, match=match):
        fd.Design().with_(**change)
