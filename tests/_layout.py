"""A report's figures as Chromium lays them out: the boxes of their texts, markers, axes
and images on the page, and what is wrong with them (overlaps, cut-off text, images too
small to read, blank bands).

The report embeds each figure as an SVG image; the probe puts each one inline at the
size it is shown, so that Chromium measures every element as a reader sees it (with the
fonts this machine has: the SVGs keep their text as text).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess

PROBE = r"""<script>
(function () {
  const rect = (el) => { const r = el.getBoundingClientRect();
    return [r.left, r.top, r.right, r.bottom]; };
  const figures = [];
  for (const img of Array.from(document.querySelectorAll('img[src^="data:image/svg+xml"]'))) {
    const bytes = Uint8Array.from(atob(img.src.split(",")[1]), (c) => c.charCodeAt(0));
    const doc = new DOMParser().parseFromString(new TextDecoder().decode(bytes), "image/svg+xml");
    const svg = document.importNode(doc.documentElement, true);
    const shown = img.getBoundingClientRect().width;
    const vb = svg.viewBox.baseVal;
    svg.setAttribute("width", shown);
    svg.setAttribute("height", shown * vb.height / vb.width);
    const section = img.closest("section");
    const alt = img.alt;
    img.replaceWith(svg);
    const group = (el) => { const g = el.closest("g[id]"); return g ? g.id : ""; };
    const axes = Array.from(svg.querySelectorAll("g[id^=axes_]")).map((g) => {
      const patch = g.querySelector(":scope > g[id^=patch_] path");
      return patch ? rect(patch) : null; }).filter((r) => r);
    const leaves = Array.from(svg.querySelectorAll("path, use, text, image")).filter(
      (el) => !el.closest("g[id=patch_1]") && el.getBBox().width + el.getBBox().height > 0);
    figures.push({
      section: section ? section.id : "", alt: alt, svg: rect(svg),
      texts: Array.from(svg.querySelectorAll("text")).map((t) => ({
        text: t.textContent, group: group(t), box: rect(t) })),
      markers: Array.from(svg.querySelectorAll("g[id=peak-marker] use")).map(rect),
      axes: axes,
      images: Array.from(svg.querySelectorAll("image[id=scan-image]")).map(rect),
      content: leaves.map(rect),
    });
  }
  const pre = document.createElement("pre");
  pre.id = "layout";
  pre.textContent = JSON.stringify(figures);
  document.body.appendChild(pre);
})();
</script>"""


def chromium(tmp_path, *args) -> subprocess.CompletedProcess:
    """Headless Chromium on ``args``, its profile under ``tmp_path``."""
    exe = shutil.which("chromium")
    assert exe, "scripts/setup installs Debian's chromium"
    return subprocess.run(
        [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def layout(page: str, tmp_path, width: int = 1200) -> list[dict]:
    """Each figure of the HTML ``page`` as Chromium lays it out ``width`` px wide."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    probe = tmp_path / "layout.html"
    probe.write_text(page.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    run = chromium(tmp_path, f"--window-size={width},2000", "--dump-dom", probe.as_uri())
    assert run.returncode == 0, run.stderr[-2000:]
    found = re.search(r'<pre id="layout">(.*?)</pre>', run.stdout, re.S)
    assert found, "the probe did not run: " + run.stderr[-2000:]
    text = found.group(1).replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&")
    return json.loads(text)


def _overlap(a, b) -> float:
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w * h if w > 0 and h > 0 else 0.0


def _inside(a, b, margin: float) -> bool:
    return (
        a[0] >= b[0] + margin
        and a[1] >= b[1] + margin
        and a[2] <= b[2] - margin
        and a[3] <= b[3] - margin
    )


def problems(
    figures: list[dict], min_image_px: float = 400.0, max_blank_px: float = 40.0
) -> list[str]:
    """What a reader would trip over, one line each (none: the layout is right).

    Texts that overlap each other (by more than a square pixel) or leave their figure;
    a peak label that crosses its axes' frame or covers a marker; a scan image (in the
    image and measured sections) narrower than ``min_image_px``; a band of blank
    figure wider than ``max_blank_px`` at any side.
    """
    out = []
    for f in figures:
        where = f"{f['section']}/{f['alt']}"
        texts = [t for t in f["texts"] if t["text"].strip()]
        for i, a in enumerate(texts):
            for b in texts[i + 1 :]:
                if _overlap(a["box"], b["box"]) > 1.0:
                    out.append(f"{where}: {a['text']!r} overlaps {b['text']!r}")
            if not _inside(a["box"], f["svg"], -0.5):
                out.append(f"{where}: {a['text']!r} runs off the figure")
        for t in texts:
            if t["group"] != "peak-label":
                continue
            if not any(_inside(t["box"], ax, 1.0) for ax in f["axes"]):
                out.append(f"{where}: peak label {t['text']!r} crosses its axes' frame")
            if any(_overlap(t["box"], m) > 0 for m in f["markers"]):
                out.append(f"{where}: peak label {t['text']!r} covers a marker")
        if f["section"] in ("image", "measured"):
            for im in f["images"]:
                if im[2] - im[0] < min_image_px:
                    out.append(f"{where}: a scan image {im[2] - im[0]:.0f} px wide")
        if f["content"]:
            c = [min(r[0] for r in f["content"]), min(r[1] for r in f["content"])]
            c += [max(r[2] for r in f["content"]), max(r[3] for r in f["content"])]
            s = f["svg"]
            for side, blank in zip(
                ("left", "top", "right", "bottom"),
                (c[0] - s[0], c[1] - s[1], s[2] - c[2], s[3] - c[3]),
                strict=True,
            ):
                if blank > max_blank_px:
                    out.append(f"{where}: {blank:.0f} px blank at the {side}")
    return out
