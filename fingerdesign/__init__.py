"""fingerdesign: design robotic fingertips that filter surface features mechanically.

The pipeline: parameters -> build123d solid -> section profile ->
:mod:`strainmodel` -> response -> report. Here:

* designs: :class:`Design` and its parts :class:`Body`, :class:`Groove`,
  :class:`Insert`, :class:`Bump`, :class:`Membrane`, :class:`Scan` (frozen,
  validated, mm), read from TOML by :func:`load_design`;
* CAD: :func:`build` makes every part a build123d solid (:class:`Finger`);
* sections: :func:`section` / :func:`sections` cut them (or any build123d solid)
  into strainmodel profiles, :func:`solver_kwargs` gives the membrane's clamps and
  gauge;
* prediction: :func:`predict` analyses a design (:class:`Prediction`: strain against
  position, ghosts, depth, selectivity, the predicted scan image; ``plot``, rich
  display in a notebook; its image in two processes where it is large:
  :func:`image_workers`) and :func:`render_report` writes it as one HTML page;
* pipelines (what the commands run, for scripts too): :func:`predict_report`,
  :func:`demo`, :func:`compare_report`, each reporting ``progress(stage, done, total)``;
* design search: :func:`load_spec` reads a design file with a ``[search]`` table,
  :func:`run_study` finds the fingers that best see its ``[target]`` and ignore its
  ``[[distractor]]`` features robustly over its ``[tolerance]`` (:func:`evaluate`:
  the objectives of one design, on :func:`analytic_section`);
* the rig: :func:`plan_for` (a design's scan as a rig plan), :func:`scan_design`
  (run it; ports ``"sim"``: :func:`virtual_rig`, the finger over braille as a
  :func:`strain_field`) and :func:`compare_scan` (measured vs predicted;
  :func:`compare_daq` for DAQ recordings of the SI's rig);
* test plates to print: :func:`load_plate_spec` reads a :class:`PlateSpec` (braille
  text of a :data:`PRESETS` standard, graded :class:`DotArray` s, corner fiducials),
  :func:`build_plate` / :func:`export_plate` make it; :func:`printed_plate` reads the
  printed dots back as a plate record (:func:`plate_of`), which predictions, the
  virtual rig and the comparison take (``plate=``), and :func:`load_plate` as a
  strainmodel plate.

``import fingerdesign`` does not load build123d (about 2 s): :func:`build` does.
"""

from ._cache import CacheWarning
from ._cad import Finger, build, cached_build
from ._coverage import Coverage, fit_coverage
from ._demo import si_checks
from ._depths import MAX_DEPTHS, DepthStudy, depth_study
from ._design import (
    Body,
    Bump,
    BumpKind,
    BumpShape,
    Design,
    FeatureKind,
    Groove,
    GrooveShape,
    Insert,
    Membrane,
    Model,
    Scan,
    ScanKind,
    SurfaceFeature,
    Target,
    Tolerance,
    default_design,
    design_table,
    design_to_toml,
    load_design,
    read_face,
)
from ._errors import DesignError, FingerDesignError, SectionError
from ._examples import copy_examples, example, examples, examples_folder, schema, sketch
from ._fit import Fit, Fitted, fit_scan, fit_workers
from ._pipelines import (
    DEMO_BASELINE_SCENES,
    DemoStopped,
    compare_report,
    demo,
    predict_report,
    process_recording,
    write_json,
)
from ._plates import (
    PRESETS,
    REQUIRED,
    SHAPE_KINDS,
    BrailleDims,
    BrailleText,
    DotArray,
    PlateSpec,
    ShapeKind,
    build_plate,
    export_plate,
    load_plate_spec,
    register_shape,
)
from ._platetable import printed_plate
from ._predict import Prediction, image_workers, predict, sheet_level
from ._records import default_plate_origin, load_plate, plate_of, plate_record
from ._report import render_report
from ._rigrun import SIM, Bench, check_ports, compare_daq, compare_scan, plan_for, scan_design
from ._search import Search, Study, evaluate, load_spec, optimize, run_study
from ._section import analytic_section, footprint, section, sections, solver_kwargs
from ._surfaces import MeshSurface, load_surface, surface_of_solid, surface_record
from ._values import MAX_TEXT
from ._world import StrainField, Twin, strain_field, virtual_rig

__version__ = "0.1.0"
__all__ = [
    "DEMO_BASELINE_SCENES",
    "MAX_DEPTHS",
    "MAX_TEXT",
    "PRESETS",
    "REQUIRED",
    "SHAPE_KINDS",
    "SIM",
    "Bench",
    "Body",
    "BrailleDims",
    "BrailleText",
    "Bump",
    "BumpKind",
    "BumpShape",
    "CacheWarning",
    "Coverage",
    "DemoStopped",
    "DepthStudy",
    "Design",
    "DesignError",
    "DotArray",
    "FeatureKind",
    "Finger",
    "FingerDesignError",
    "Fit",
    "Fitted",
    "Groove",
    "GrooveShape",
    "Insert",
    "Membrane",
    "MeshSurface",
    "Model",
    "PlateSpec",
    "Prediction",
    "Scan",
    "ScanKind",
    "Search",
    "SectionError",
    "ShapeKind",
    "StrainField",
    "Study",
    "SurfaceFeature",
    "Target",
    "Tolerance",
    "Twin",
    "__version__",
    "analytic_section",
    "build",
    "build_plate",
    "cached_build",
    "check_ports",
    "compare_daq",
    "compare_report",
    "compare_scan",
    "copy_examples",
    "default_design",
    "default_plate_origin",
    "demo",
    "depth_study",
    "design_table",
    "design_to_toml",
    "evaluate",
    "example",
    "examples",
    "examples_folder",
    "export_plate",
    "fit_coverage",
    "fit_scan",
    "fit_workers",
    "footprint",
    "image_workers",
    "load_design",
    "load_plate",
    "load_plate_spec",
    "load_spec",
    "load_surface",
    "optimize",
    "plan_for",
    "plate_of",
    "plate_record",
    "predict",
    "predict_report",
    "printed_plate",
    "process_recording",
    "read_face",
    "register_shape",
    "render_report",
    "run_study",
    "scan_design",
    "schema",
    "section",
    "sections",
    "sheet_level",
    "si_checks",
    "sketch",
    "solver_kwargs",
    "strain_field",
    "surface_of_solid",
    "surface_record",
    "virtual_rig",
    "write_json",
]
