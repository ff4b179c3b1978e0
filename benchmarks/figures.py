"""The benchmark figures the README and docs quote, written from the result files.

Every number the project's pages quote from a benchmark stands between two markers::

    <!-- fig NAME -->...<!-- /fig -->

and is written here, by the function ``NAME`` below, from ``benchmarks/results/*.json``
(with the machine and the date each was measured on). ``python benchmarks/figures.py``
rewrites every such span in place after a benchmark has run; ``--check`` only says which
spans disagree with the results (the suite runs it: ``tests/test_benchmarks.py``). So
to change the words around a figure, change them here; to change a figure, run its
benchmark.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
PAGES = ("README.md", "docs/benchmarks.md", "docs/model.md", "docs/rig.md", "docs/testing.md")
SPAN = re.compile(
    r"<!-- fig (?P<name>[a-z][a-z0-9_.]*) -->(?P<body>(?:(?!<!-- /?fig[ >]).)*?)<!-- /fig -->", re.S
)
MARKER = re.compile(r"<!-- /?fig[ >]")


def load(name: str) -> dict:
    """``results/NAME.json`` (a ``--quick`` run's is refused: the pages quote full runs)."""
    r = json.loads((RESULTS / f"{name}.json").read_text(encoding="utf-8"))
    if r.get("environment", {}).get("quick"):
        raise ValueError(f"benchmarks/results/{name}.json is a --quick run: rerun it in full")
    return r


def t(seconds: float) -> str:
    """A time as the pages write it: 3 significant figures, in µs, ms or s (minutes
    from 1000 s)."""
    if seconds < 1e-3:
        return f"{seconds * 1e6:.3g} µs"
    if seconds < 1:
        return f"{seconds * 1e3:.3g} ms"
    if seconds >= 1000:
        return f"{seconds / 60:.3g} min"
    return f"{seconds:.3g} s"


def x(ratio: float) -> str:
    """A ratio: 1.46x, 183x, 16 000x."""
    if ratio >= 1000:
        return f"{round(ratio, -3):,.0f}x".replace(",", " ")
    if ratio >= 100:
        return f"{ratio:.0f}x"
    return f"{ratio:.3g}x"


def e(v: float) -> str:
    """An error or a small difference, 2 significant figures: 0.012, 8.6e-4, 1e-12."""
    if v == 0:
        return "0"
    if abs(v) >= 0.01:
        return f"{v:.2g}"
    m, p = f"{v:.1e}".split("e")
    return f"{m.rstrip('0').rstrip('.')}e{int(p)}"


def n(count: int) -> str:
    """A count: 204 684."""
    return f"{count:,}".replace(",", " ")


def mb(v: float) -> str:
    return f"{v:.0f} MB"


def stamp(r: dict) -> str:
    """Where and when a result was measured: its date, processor, cores and commit."""
    env = r["environment"]
    return (
        f"(measured {env['date']} on {env['cpu']}, {env['cores']} cores, Python "
        f"{env['python']}, commit {env['commit']})"
    )


def same(difference: float) -> str:
    """What a largest difference between two answers says."""
    if difference == 0:
        return "the same image to the last bit"
    return f"images differing by up to {e(difference)}"


def met(value: float, target: float) -> str:
    return "met" if value <= target else "not met"


# --- one function per quoted span ---------------------------------------------------


def solver() -> str:
    r = load("solver")
    rows = {(q["scene"], q["method"], q["setting"]): q for q in r["rows"]}
    scenes = list(dict.fromkeys(q["scene"] for q in r["rows"]))

    def cell(scene: str, method: str, setting: str) -> str:
        q = rows.get((scene, method, setting))
        if q is None:
            return "-"
        if "refused" in q:
            why = q["refused"].split(": ", 1)[-1]
            return (
                "refuses ("
                + ("walls" if "walls" in why else "two apexes" if "apex" in why else why)
                + ")"
            )
        err = "exact" if q["max_error"] < 1e-12 else f"error {e(q['max_error'])}"
        return f"{t(q['seconds'])}, {err}"

    out = [
        f"| scene ({r['positions']} positions) | closed form / auto | exact at tolerance 1e-6 "
        "| SI model, 8001 points | grid, 401 points (scaled) |",
        "|---|---|---|---|---|",
    ]
    for s in scenes:
        first = cell(s, "closed_form", "-")
        if first == "-":
            first = "auto: " + cell(s, "auto", "tolerance 1e-6")
        out.append(
            f"| {s} | {first} | {cell(s, 'exact', 'tolerance 1e-06')} "
            f"| {cell(s, 'si_model', '8001 points')} | {cell(s, 'grid', '401 points')} |"
        )
    g = r["targets"]
    out += [
        "",
        f"Against the targets: the exact solver reaches 1e-6 on the semicircle sweep in "
        f"{g['exact_1e-6_ms']:.3g} ms (target 20 ms: {met(g['exact_1e-6_ms'], 20)}); at the "
        f"grid's best accuracy ({e(g['grid_best_error'])}) it is "
        f"{x(g['speedup_vs_grid_at_equal_accuracy'])} faster than the grid baseline (target "
        f"100x); `auto` on primitive scenes costs {g['auto_us_per_position_primitives']:.2g} µs "
        f"per position. {stamp(r)}",
    ]
    return "\n".join(out)


def cad() -> str:
    r = load("cad")
    out = [
        "| preset | build (all parts) | section at y = 0 |",
        "|---|---|---|",
        f"| baseline: box - box | {t(r['baseline_build_s'])} | {t(r['baseline_section_s'])} |",
    ]
    for name, p in r["presets"].items():
        label = name + (" (default)" if name == "groove5" else "")
        out.append(f"| {label} | {t(p['build_s'])} | {t(p['section_s'])} |")
    g = r["presets"]["groove5"]
    both = g["build_s"] + g["section_s"]
    out += [
        "",
        f"The default finger is built and sectioned in {t(both)} (target 0.3 s: "
        f"{met(both, 0.3)}). `import build123d` takes {t(r['import_build123d_s'])} in a fresh "
        f"interpreter, `import fingerdesign` {t(r['import_fingerdesign_s'])}. {stamp(r)}",
    ]
    return "\n".join(out)


def export() -> str:
    r = load("export")
    names = list(r["presets"])
    out = ["| tolerance | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for i, tol in enumerate(r["tolerances_mm"]):
        cells = []
        for name in names:
            q = r["presets"][name]["rows"][i]
            cells.append(f"{t(q['seconds'])}, {n(q['triangles'])} triangles")
        out.append(f"| {tol:g} mm | " + " | ".join(cells) + " |")
    cells = []
    for name in names:
        b = r["presets"][name]["baseline_export_stl_body"]
        cells.append(f"{t(b['seconds'])}, {n(b['triangles'])} triangles")
    out.append("| baseline `export_stl(body)` | " + " | ".join(cells) + " |")
    return "\n".join(out) + f"\n\n{stamp(r)}"


def image() -> str:
    r = load("image")
    si = r["SI scan 66x25 at 0.5 mm, fixed height"]
    own = r["SI scan 66x25 at 0.5 mm, fixed height, each section its own sweep"]
    ride = r["SI scan 66x25 at 0.5 mm, riding"]
    thick = r["SI scan 66x25 at 0.5 mm, fixed height, t = 0.3 mm"]
    fine = r["same area at 0.1 mm, fixed height"]
    fine2 = r["same area at 0.1 mm, fixed height, 2 processes"]
    el = r["16x6 window at 0.5 mm, elastic (t = 0.3 mm, 3 %)"]
    el2 = r["16x6 window at 0.5 mm, elastic (t = 0.3 mm, 3 %), 2 processes"]
    base = r["baseline: solve per pixel, SI scan (scaled)"]
    return (
        f"The SI's scan (66 x 25 positions at 0.5 mm, 3 strips) at the rig's fixed height "
        f"takes {t(si['seconds'])} (target 1 s: {met(si['seconds'], 1)}); each section its "
        f"own sweep {t(own['seconds'])} ({x(own['seconds'] / si['seconds'])} the time of "
        f"sweeping them as one); riding contact {t(ride['seconds'])}; with a 0.3 mm membrane "
        f"{t(thick['seconds'])}, {x(thick['seconds'] / si['seconds'])} the taut image "
        f"(target 1.2x: {met(thick['seconds'] / si['seconds'], 1.2)}); the per-pixel "
        f"baseline would take about {t(base['seconds'])}. The "
        f"same area at 0.1 mm pitch ({n(fine['pixels'])} pixels) takes {t(fine['seconds'])} "
        f"(target 10 s: {met(fine['seconds'], 10)}), in two processes "
        f"{t(fine2['seconds'])} ({x(fine2['speedup'])}; {same(fine2['max_difference'])}); "
        f"a 16 x 6 window at the elastic "
        f"level {t(el['seconds'])}, in two processes {t(el2['seconds'])} "
        f"({x(el2['speedup'])}; {same(el2['max_difference'])}). {stamp(r)}"
    )


def levels() -> str:
    r = load("levels")
    a = r["SI semicircle, b = 5 mm"]
    thin = r["SI semicircle, t = 0.01 mm"]
    cad = r["cap under the groove5 CAD section"]
    b = r["braille window (quickscan)"]

    def ratio(scene, name):
        return x(scene[name]["seconds"] / scene["thick"]["seconds"])

    return (
        f"One run, on the semicircle ({a['taut']['positions']} positions, t = 0.3 mm): taut "
        f"{t(a['taut']['seconds'])} (off by up to {100 * a['taut']['max_error_vs_elastic']:.2g} "
        f"% strain from the elastic answer), thick {t(a['thick']['seconds'])} (off by "
        f"{100 * a['thick']['max_error_vs_elastic']:.2g} %), elastic {t(a['elastic']['seconds'])} "
        f"({ratio(a, 'elastic')} the thick level, target 10x: "
        f"{met(a['elastic']['seconds'], 10 * a['thick']['seconds'])}; its own error bound up to "
        f"{e(a['elastic']['max_own_bound'])} strain, target 1e-4: "
        f"{met(a['elastic']['max_own_bound'], 1e-4)}); auto at 1e-3 {ratio(a, 'auto 0.001')} "
        f"the thick level, off by {e(a['auto 0.001']['max_error_vs_elastic'])}. On a 0.01 mm "
        f"membrane ({thin['thick']['positions']} positions): elastic "
        f"{ratio(thin, 'elastic')} the thick level, auto at 1e-3 {ratio(thin, 'auto 0.001')} "
        f"(target 3x: {met(thin['auto 0.001']['seconds'], 3 * thin['thick']['seconds'])}; "
        f"{thin['auto 0.001']['elastic_positions']} positions bent, off by "
        f"{e(thin['auto 0.001']['max_error_vs_elastic'])}). Under the groove5 CAD section "
        f"elastic {ratio(cad, 'elastic')}; on the braille window ({b['taut']['positions']} "
        f"positions) {t(b['taut']['seconds'])} / {t(b['thick']['seconds'])} / "
        f"{t(b['elastic']['seconds'])}. {stamp(r)}"
    )


def sheet() -> str:
    r = load("sheet")
    one, tol, w = r["one_solve"], r["tolerances"], r["window"]
    base = r["strips_seconds"]
    first, second = w["workers"]["1"], w["workers"]["2"]
    n_auto = next(iter(r["auto"].values()))["positions"]
    return (
        f"One sheet solve of the SI's dot under the 5 mm groove finger (three strips, to 1e-4 "
        f"strain) takes {t(one['0.0']['seconds'])} at tension ratio 0 and "
        f"{t(one['1.0']['seconds'])} at ratio 1 (target 1 s: "
        f"{met(one['1.0']['seconds'], 1.0)}; {x(one['1.0']['seconds'] / base)} the strips' "
        f"{t(base)}, which are off the sheet at ratio 1 by {e(r['strips_error_at_ratio_1'])}); "
        f"to 1e-3 / 1e-4 / 1e-5: {t(tol['0.001']['seconds'])} / {t(tol['0.0001']['seconds'])} / "
        f"{t(tol['1e-05']['seconds'])}, off the sheet to 1e-6 by {e(tol['0.001']['error'])} / "
        f"{e(tol['0.0001']['error'])} / {e(tol['1e-05']['error'])}. The {w['nx']} x {w['ny']} "
        f'window of "abc" at 0.5 mm pixels at ratio 1 takes {t(first["seconds"])} in one '
        f"process ({t(first['per_position'])} a position) and {t(second['seconds'])} on two "
        f"Dask workers "
        f"({x(first['seconds'] / second['seconds'])}; the same image: "
        f"{'yes' if w['same_image'] else 'no'}). Under `auto` at 1e-3 on a window of "
        f"{n_auto} positions: "
        + "; ".join(
            f"ratio {k}: {t(v['auto_seconds'])} against {t(v['sheet_seconds'])} for the sheet "
            f"everywhere ({v['solved']} of {v['positions']} positions solved, off it by "
            f"{e(v['max_difference'])})"
            for k, v in r["auto"].items()
        )
        + f". {stamp(r)}"
    )


def report() -> str:
    r = load("report")
    return (
        f"All analyses of the default finger take {t(r['predict_s'])} (its scan image "
        f"{t(r['image_s'])}), rendering the HTML {t(r['render_s'])} (target 0.5 s: "
        f"{met(r['render_s'], 0.5)}); one matplotlib PNG, the baseline, "
        f"{t(r['baseline_one_png_s'])}; the page is {r['report_bytes'] / 1e3:.0f} kB. "
        f"{stamp(r)}"
    )


def commands() -> str:
    r = load("commands")
    floor, cold = r["import_floor_s"], r["predict_uncached_s"]
    predict = (
        f"`fingerdesign predict examples/groove5.toml` {t(r['predict_s'])} with the section "
        f"cache (its finger cut before: no CAD loaded; target 1.5 s: "
        f"{met(r['predict_s'], 1.5)}), {t(cold)} without it ({x(cold / floor)} the floor; "
        f"target 1.3x: {met(cold / floor, 1.3)})"
    )
    demo = (
        f"`fingerdesign demo` {t(r['demo_s'])} (target 6 s: {met(r['demo_s'], 6)}), "
        f"{t(r['demo_uncached_s'])} without the cache"
    )
    return (
        f"The floor {t(floor)}, {t(r['import_floor_frozen_exit_s'])} with the command's exit "
        f"(Python alone: {t(r['python_alone_s'])}): {predict}; {demo}; the same demo beside "
        f"two busy processes a core (3x oversubscribed) {t(r['demo_loaded_3x_s'])} (that "
        f"its numbers are the quiet run's is a test's, `tests/fingerdesign/test_cli.py`); "
        f"`fingerdesign sim` prints its ports in {t(r['sim_ports_s'])} (target 1.5 s: "
        f"{met(r['sim_ports_s'], 1.5)}). {stamp(r)}"
    )


def commands_demo() -> str:
    r = load("commands")
    return (
        f"{t(r['demo_s'])} on a quiet {r['environment']['cores']}-core machine, "
        f"{t(r['demo_loaded_3x_s'])} beside two busy processes a core"
    )


def commands_predict() -> str:
    r = load("commands")
    return (
        f"{t(r['predict_uncached_s'])} for the default design the first time, of which "
        f"{t(r['import_floor_s'])} is importing build123d, trimesh, matplotlib and scipy, and "
        f"{t(r['predict_s'])} once its finger is in the section cache"
    )


def simtime() -> str:
    r = load("simtime")
    c = r["cases"]

    def case(key: str) -> str:
        q = c[key]
        same = (
            "the same recording bit for bit as a quiet reference"
            if q["same_recording"]
            else (
                f"not the same recording (its touch image correlates {q['image_correlation']:.5f} "
                "with the reference)"
            )
        )
        lost = f", {q['frames_lost']} frames lost" if q["frames_lost"] else ""
        return f"{t(q['seconds'])}{lost}, {same}"

    return (
        f"{r['touches']} touches on simulated time: quiet {case('simulated, quiet')}; loaded "
        f"{case('simulated, loaded')}. In real time at 50x: quiet "
        f"{case('real time 50x (baseline), quiet')}; loaded "
        f"{case('real time 50x (baseline), loaded')}. {stamp(r)}"
    )


def simtime_quiet() -> str:
    return t(load("simtime")["cases"]["simulated, quiet"]["seconds"])


def fit() -> str:
    r = load("fit")
    off = r["plate_offset_and_correlation"]
    return (
        f"{t(r['compare_and_fit_1_process_s'])} in one process, "
        f"{t(r['compare_and_fit_2_processes_s'])} in two spawned for the fit "
        f"({x(r['speed_up'])}) and {t(r['compare_and_fit_2_started_ahead_s'])} in two "
        f"started ahead ({x(r['speed_up_started_ahead'])}), the same parameters each time "
        f"(plate offset {off[0]:.4g}, {off[1]:.4g} mm; correlation {off[2]:.5f}). "
        f"{fit_coverage(r)} {stamp(r)}"
    )


SENSOR_NAMES = {"ideal": "the ideal sensor", "history": "a sensor history drawn at random"}


def fit_coverage(r: dict | None = None) -> str:
    r = r or load("fit")
    cov = r.get("coverage")
    if not cov:
        return "(coverage not measured)"
    said = [
        f"with {SENSOR_NAMES.get(s, f'the {s} sensor')} the truth lay within one reported "
        f"sigma {c['within_1_sigma']:.0%}"
        f" and within two {c['within_2_sigma']:.0%} of the time ({len(c['abs_z'])} values; "
        f"{c['poor_fits']} of {c['twins']} fits correlated below 0.999)"
        for s, c in cov.items()
    ]
    twins = next(iter(cov.values()))["twins"]
    return f"Over {twins} twins drawn at random: " + "; ".join(said) + " (honest: 68 %, 95 %)."


def _two(v) -> str:
    """Two decimals, or a dash for none."""
    return "-" if v is None else f"{v:.2f}"


def streaks() -> str:
    r = load("streaks")
    nx, ny = r["window"]
    depths = [str(d) for d in r["depths"]]
    head = (
        "| image | "
        + " | ".join(
            f"{d} mm: prediction | fit | history-free | streaks | separation" for d in depths
        )
        + " |"
    )
    rule = "|---|" + "---|---|---|---|---|" * len(depths)
    rows = []
    for method in r["cases"][depths[0]]["methods"]:
        cells = []
        for d in depths:
            v = r["cases"][d]["methods"][method]
            fit = f"{v['vs_fit']:.4f}" if "vs_fit" in v else "-"
            cells.append(
                f"{v['vs_prediction']:.4f} | {fit} | {v['vs_history_free']:.4f} | "
                f"{v['streaks']:.1%} | {_two(v.get('separation'))}"
            )
        rows.append(f"| {method} | " + " | ".join(cells) + " |")
    last = r["cases"][depths[-1]]
    same = all(r["cases"][d]["history_free_unchanged"] for d in depths)
    return (
        f"The twin's {nx} x {ny} scan of abc at touch depths of {' and '.join(depths)} mm, "
        "its sensor with the default history: each image's correlation with the design's "
        "prediction, with the fit to it, and with the history-free recording's image, and "
        "the streaks' share (what that image, scaled, lacks; the filtered rows are "
        "measured against the unfiltered history-free image, so their share counts the "
        "blur too), and the dots' separation (the depth of the valleys between peaks "
        "along x, as a share of the peaks: "
        + ", ".join(
            f"{_two(r['cases'][d].get('history_free_separation'))} over "
            f"{r['cases'][d].get('valleys', 0)} valleys in the history-free image at {d} mm"
            for d in depths
        )
        + ").\n\n"
        + "\n".join([head, rule, *rows])
        + f"\n\nA recording without a history is {'unchanged' if same else 'CHANGED'} by "
        f"the history baseline. Processing with it took {t(last['history_s'])} against the "
        f"global baseline's {t(last['global_s'])} ({x(last['history_s'] / last['global_s'])}). "
        f"{stamp(r)}"
    )


def process() -> str:
    r = load("process")
    return (
        f"{r['touches']} touches x {r['samples_per_touch']} samples x {r['strips']} strips. "
        f"As float32 volts in a memory-mapped file through `rig.touch_peaks`: "
        f"{t(r['memmap_s'])} and {mb(r['memmap_peak_mb'])} of traced memory, "
        f"{t(r['memmap_lowpass_s'])} with a 20 Hz low-pass, against a baseline that loads "
        f"the recording whole ({t(r['baseline_in_memory_s'])}, "
        f"{mb(r['baseline_in_memory_peak_mb'])}). As a recorded scan directory through "
        f"`rig.process_scan` (clock fit and segmentation by events included): "
        f"{t(r['recorded_scan_s'])} and {mb(r['recorded_scan_peak_mb'])}, "
        f"{t(r['recorded_scan_lowpass_s'])} and {mb(r['recorded_scan_lowpass_peak_mb'])} "
        f"with the low-pass (target 5 s: {met(r['recorded_scan_lowpass_s'], 5)}). {stamp(r)}"
    )


def daq() -> str:
    r = load("daq")
    return (
        f"{r['rows'] / 1e6:.3g} million rows ({r['file_mb']:.0f} MB) imaged by "
        f"`rig.process_daq` in {t(r['process_daq_s'])}, {mb(r['process_daq_peak_mb'])} of "
        f"traced memory and {mb(r['process_daq_reader_mb'])} in the reader, against the R "
        f"code's way (`np.loadtxt` of the whole file, then the same peaks): "
        f"{t(r['baseline_loadtxt_s'])} and {mb(r['baseline_loadtxt_peak_mb'])}; the images "
        f"agree to {e(r['max_abs_difference'])}. {stamp(r)}"
    )


def daq_short() -> str:
    r = load("daq")
    return (
        f"the SI's scan, {r['rows'] / 1e6:.3g} million rows: {t(r['process_daq_s'])} and "
        f"{mb(r['process_daq_peak_mb'] + r['process_daq_reader_mb'])} of memory"
    )


def rig() -> str:
    r = load("rig")
    c, s, a = r["clock"], r["clock, slow start"], r["align"]

    def ms(q: dict) -> str:
        v = q["max_error_ms"]
        return f"{v / 1e3:.3g} s" if v >= 1000 else f"{v:.0f} ms" if v >= 10 else f"{v:.2g} ms"

    ls, la = "least squares (baseline)", "least area, block minima"
    hs, hb = "hull edge, strided points", "hull edge, block minima (ours)"
    ib, nm = "integer search (baseline)", "integer + Nelder-Mead (ours)"
    return (
        f"Over an hour at 500 Hz, frames in chunks of 10 with 1-3 ms of latency and 2 % of "
        f"chunks up to 0.3 s late: least squares is off by up to {ms(c[ls])}; least area "
        f"over per-block earliest arrivals by {ms(c[la])} in {t(c[la]['seconds'])}, our "
        f"lower-hull edge of the same blocks by {ms(c[hb])} in {t(c[hb]['seconds'])}; the "
        f"hull edge of points at a stride by {ms(c[hs])}. With a slow start's backlog of "
        f"60 s: least squares off by {ms(s[ls])}, least area by {ms(s[la])}, the hull edge "
        f"by {ms(s[hb])}. Aligning a 3 x 25 x 66 image at a random sub-pixel offset: the "
        f"best integer shift is off by up to {a[ib]['max_error_px']:.2g} px in "
        f"{t(a[ib]['seconds'])}, integer search plus Nelder-Mead by "
        f"{a[nm]['max_error_px']:.2g} px in {t(a[nm]['seconds'])}. {stamp(r)}"
    )


def two_sided() -> str:
    r = load("two_sided")
    out = [
        "| preset | positions with the finger in reach | `sm.sweep` | funnel at every position "
        "| largest difference |",
        "|---|---|---|---|---|",
    ]
    for name, q in r.items():
        if name == "environment":
            continue
        out.append(
            f"| {name} | {q['finger_in_reach']} | {t(q['hulls_s'])} | {t(q['funnel_s'])} "
            f"| {e(q['max_abs_difference'])} |"
        )
    return "\n".join(out) + f"\n\n{stamp(r)}"


def dense() -> str:
    r = load("dense")
    return (
        f"{r['surface_points']} surface points, {r['positions']} positions: "
        f'`sm.sweep(method="exact")` {t(r["exact_sweep_s"])} (the lift {t(r["lift_s"])}; '
        f"the lift gathered at each position, as before: {t(r['lift_before_s'])}), the "
        f"ConvexHull baseline {t(r['convexhull_baseline_s'])}: "
        f"{x(r['speedup_vs_convexhull'])}; from the closed form on the exact plate "
        f"{e(r['exact_error_vs_closed_form'])} and {e(r['convexhull_error_vs_closed_form'])}. "
        f"{stamp(r)}"
    )


def surfaces() -> str:
    r = load("surfaces")
    ride, fix = r["image"]["riding"], r["image"]["fixed"]
    return (
        f"The example plate at a {r['chord_error_mm']:.2g} mm chord error "
        f"({n(r['triangles'])} triangles): its sections for 3 strips x 25 rows in "
        f"{t(r['sections_75_s'])} (x 3 samples across each strip: {t(r['sections_225_s'])}), "
        f"against {t(r['trimesh_multiplane_75_s'])} for trimesh's `mesh_multiplane` on the "
        f"same planes ({x(r['speedup_vs_trimesh'])}); reading it as a surface "
        f"{t(r['load_surface_s'])}; a {n(r['image_pixels'])}-pixel image of its braille over "
        f"the mesh in {t(ride['mesh_s'])} riding / {t(fix['mesh_s'])} at a fixed height, "
        f"{x(ride['ratio'])} / {x(fix['ratio'])} the analytic plate's, "
        f"{e(ride['max_difference'])} / {e(fix['max_difference'])} strain from it (the bound "
        f"for the chord error: {e(r['difference_bound'])}). {stamp(r)}"
    )


def scaling() -> str:
    r = load("scaling")
    p, q, g = r["positions"], r["profile_points"], r["pixels"]

    def span(d: dict, unit: str) -> str:
        return (
            f"slope {d['slope']:.2g} ({n(d['n'][0])} to {n(d['n'][-1])} {unit}: "
            f"{t(d['seconds'][0])} to {t(d['seconds'][-1])})"
        )

    return (
        f"The exact sweep over a 1000-point surface: {span(p, 'positions')}; at 1001 "
        f"positions over more surface points: {span(q, 'points')}; the groove5 finger's "
        f"predicted image: {span(g, 'pixels')}. {stamp(r)}"
    )


def search() -> str:
    r = load("search")
    ev, w, s, g = r["evaluation_ms"], r["workers"], r["search"], r["grid"]
    width = s["chosen"].split("width=")[-1]
    return (
        f"A robust evaluation on the analytic section takes {ev['8']:.3g} / {ev['16']:.3g} / "
        f"{ev['32']:.3g} ms for 8 / 16 / 32 draws; on a running Dask cluster, 48 trials of 32 "
        f"draws take {t(w['1']['seconds'])} on one worker and {t(w['2']['seconds'])} on two "
        f"({x(r['speedup_2_workers'])}); the example's whole study ({s['trials']} trials, the "
        f"{r['samples']} draws its convergence test chose) takes {t(s['seconds'])} and "
        f"chooses a {width} mm rectangular groove of robust selectivity "
        f"{s['selectivity']:.3g}, against {g['best_selectivity']:.3g} for the best of the "
        f"baseline, an exhaustive grid of {g['evaluations']} groove widths "
        f"({t(g['seconds'])}, best at {g['width_mm']:g} mm). {stamp(r)}"
    )


def search_short() -> str:
    s = load("search")["search"]
    width = s["chosen"].split("width=")[-1]
    return f"a {width} mm rectangular groove, robust selectivity {s['selectivity']:.3g}"


# --- rewriting and checking ---------------------------------------------------------


def spans(text: str):
    """(name, the text between its markers, the span, whether it is a block) for each
    quoted figure.

    A block's markers stand at the start and the end of lines (its text on lines of its
    own); any other figure is inline, within a line, never at its start (Markdown reads
    a line that begins with an HTML comment as raw HTML). Markers without their pair are
    refused.
    """
    found = list(SPAN.finditer(text))
    paired = {m.start() for m in found} | {m.end() - len("<!-- /fig -->") for m in found}
    for m in MARKER.finditer(text):
        if m.start() not in paired:
            line = text.count("\n", 0, m.start()) + 1
            raise ValueError(f"line {line}: a figure's marker without its pair")
    for m in found:
        starts = m.start() == 0 or text[m.start() - 1] == "\n"
        ends = m.end() == len(text) or text[m.end()] == "\n"
        if starts and not ends:
            line = text.count("\n", 0, m.start()) + 1
            raise ValueError(
                f"line {line}: the figure {m.group('name')!r} begins a line but ends within "
                "one: put it within the sentence's line, or on lines of its own"
            )
        yield m.group("name"), m.group("body"), m.span("body"), starts and ends


def run(name: str) -> str:
    """How long a benchmark's script ran: what a user should expect."""
    s = load(name)["environment"].get("run_s")
    if s is None:
        return "its run time not recorded"
    return f"about {s:.2g} s" if s < 90 else f"about {s / 60:.2g} min"


def render(name: str, block: bool = False) -> str:
    """The figure ``name`` as its span holds it.

    A block stands on lines of its own (a marker that begins a line is an HTML block in
    Markdown: text on its line would not be read as Markdown); an inline figure is one
    line within a sentence.
    """
    if name.endswith(".run"):
        text = run(name[: -len(".run")])
    else:
        fn = globals().get(name.replace(".", "_"))
        if fn is None or name.startswith("_") or not callable(fn):
            raise KeyError(f"no figure named {name!r} in benchmarks/figures.py")
        text = fn()
    if block:
        return "\n" + text + "\n"
    if "\n" in text:
        raise ValueError(f"the figure {name!r} is a block: its marker must begin a line")
    return text


def rewritten(text: str) -> str:
    """``text`` with every figure's span written afresh from the results."""
    out, last = [], 0
    for name, _, (a, b), block in spans(text):
        out += [text[last:a], render(name, block)]
        last = b
    return "".join(out) + text[last:]


def disagreements(root: Path = ROOT) -> list[str]:
    """Each quoted span that is not what its result file says, as 'page: name'."""
    bad = []
    for page in PAGES:
        path = root / page
        if not path.exists():
            continue
        for name, body, _, block in spans(path.read_text(encoding="utf-8")):
            if body != render(name, block):
                bad.append(f"{page}: {name}")
    return bad


def main(argv: list[str]) -> int:
    if "--check" in argv:
        bad = disagreements()
        for b in bad:
            print(f"{b} differs from benchmarks/results (run benchmarks/figures.py)")
        return 1 if bad else 0
    for page in PAGES:
        path = ROOT / page
        if path.exists():
            text = path.read_text(encoding="utf-8")
            new = rewritten(text)
            if new != text:
                path.write_text(new, encoding="utf-8")
                print(f"rewrote the figures in {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
