"""The README and docs/ link to what exists: every relative link names a file, and every #anchor a
heading of it (GitHub's anchor rule: lower case, spaces to hyphens, punctuation dropped)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _anchors(path: Path) -> set[str]:
    out = set()
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            out.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return out


def test_every_relative_link_and_anchor_resolves():
    checked = 0
    for page in PAGES:
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+://", target):
                continue
            file_part, _, anchor = target.partition("#")
            dest = (page.parent / file_part).resolve() if file_part else page
            assert dest.exists(), f"{page.name}: {target}"
            if anchor:
                assert anchor in _anchors(dest), f"{page.name}: {target}"
            checked += 1
    assert checked >= 8  # the README's documentation list and the cross-references


def test_the_docs_are_the_four_pages_the_readme_lists():
    names = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert names == {"user-guide.md", "reference.md", "validation.md", "performance.md"}
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in names:
        assert f"(docs/{name})" in readme, name


# The README's first table: its row label, the metric key and the factor from SI to the unit shown.
README_ROWS = {"body accel RMS (m/s²)": ("body_accel_rms", 1.0),
               "body accel Wk RMS (m/s²)": ("body_accel_wk_rms", 1.0),
               "suspension travel RMS (mm)": ("suspension_travel_rms", 1e3),
               "dynamic tyre load RMS (N)": ("tyre_load_rms", 1.0), "mean electrical power (W)": ("power_mean_w", 1.0),
               "time at current limit": ("current_limit_time_fraction", 100.0),
               "time derated (the winding above 140 °C)": ("derated_time_fraction", 100.0),
               "time at speed limit (\\|ω\\| ≥ 0.99·ω_max)": ("speed_limit_time_fraction", 100.0),
               "speed reference clamped": ("speed_reference_clamped_fraction", 100.0),
               "peak winding temperature (°C)": ("winding_temperature_peak_c", 1.0)}


def test_the_readmes_default_comparison_is_what_the_command_gives():
    """Every figure of the README's first table, to the digits it shows, is the default scenario's
    run now: a change that moves a metric must re-measure the front page."""
    from suspension import scenario as sc
    from suspension.sim import simulate

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## What the default comparison says", 1)[1].split("\n\n|", 1)[1].split("\n\n", 1)[0]
    rows = {cells[0]: cells[1:] for cells in ([c.strip() for c in line.strip("|").split(" | ")]
                                              for line in ("|" + section).splitlines()[2:])}
    assert set(rows) == set(README_ROWS)
    spec, _ = sc.load("iso8608_c_72kmh")
    cfg = sc.build_config(spec)
    checked = 0
    for column, variant in enumerate(("passive", "ideal", "baseline", "improved")):
        metrics = simulate(cfg, sc.build_variant(spec, variant), keep_traces=False).metrics
        for label, (key, factor) in README_ROWS.items():
            shown = rows[label][column].replace("**", "").split(" (")[0].rstrip(" %")
            if shown == "–":
                continue
            digits = len(shown.split(".")[1]) if "." in shown else 0
            assert round(metrics[key] * factor, digits) == float(shown), (variant, label, shown, metrics[key])
            checked += 1
    assert checked == 28
