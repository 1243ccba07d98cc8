"""The comparison report: one self-contained HTML file whose table is the run's metrics and whose
images are real PNGs; in a headless browser (where Chromium is installed) every image renders."""

import base64
import html
import json
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from suspension.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links, self.rows, self.cells, self.pre = [], [], {}, None, ""
        self._row, self._in_pre = None, False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag in ("a", "link", "script") and (a.get("href") or a.get("src")):
            self.links.append(a.get("href") or a.get("src"))
        if tag == "tr":
            self._row = []
        if tag == "pre":
            self._in_pre = True

    def handle_endtag(self, tag):
        if tag == "tr" and self._row:
            self.rows[self._row[0]] = self._row[1:]
            self._row = None
        if tag == "pre":
            self._in_pre = False

    def handle_data(self, data):
        if self._row is not None and data.strip():
            if self.lasttag in ("td", "th"):
                self._row.append(data.strip())
            elif self._row:
                self._row[-1] += " " + data.strip()
        if self._in_pre:
            self.pre += data


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    out, js = d / "report.html", d / "r.json"
    assert main(["compare", "half_car_iso8608_c_72kmh", "--duration", "0.6", "--skip-expect", "--report", str(out),
                 "--json", str(js)]) == 0
    return out, json.loads(js.read_text())


def test_report_is_self_contained_with_real_images_the_metrics_and_the_scenario(report):
    path, payload = report
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    variants = list(payload["variants"])
    # body, PSD, travel, tyre load, one actuator panel per EHA variant, time at each limit
    assert len(page.images) == 4 + 2 + 1
    for src in page.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert not any(re.match(r"https?://", link) for link in page.links)
    assert page.rows["metric"] == variants
    for key in ("body_accel_wk_rms", "suspension_travel_rms_front", "power_mean_w", "winding_temperature_peak_c_rear"):
        for name, cell in zip(variants, page.rows[key]):
            value = payload["variants"][name]["metrics"].get(key)
            if value is None or (name == "ideal" and key == "power_mean_w"):  # no EHA; no electrical model
                assert cell == "–"
                continue
            assert float(cell.split()[0]) == pytest.approx(value, rel=5e-4), (key, name)
            if name != "passive" and payload["variants"]["passive"]["metrics"].get(key):
                change = 100 * (value / payload["variants"]["passive"]["metrics"][key] - 1)
                assert f"({change:+.1f} %)" in cell
    assert "model: half_car" in page.pre and payload["scenario_text"].strip() == page.pre.strip()


def test_the_report_carries_the_command_lines_notes(tmp_path, capsys):
    """A reader of the report alone must see what the run's figures do not say by themselves: here
    the speed bump's shock, past ISO 2631-1's limits for the basic method (the comfort label it
    shows may understate it), and a --set that the passive car does not read."""
    out = tmp_path / "r.html"
    assert main(["compare", "speed_bump_20kmh", "--variants", "passive", "--duration", "3", "--skip-expect",
                 "--set", "eha.inertia_scale=0.5", "--report", str(out)]) == 0
    printed = [line.removeprefix("note: ") for line in capsys.readouterr().err.strip().splitlines()]
    page = out.read_text(encoding="utf-8")
    notes = re.search(r"<ul id=notes>(.*?)</ul>", page).group(1)
    shown = [html.unescape(n) for n in re.findall(r"<li>(.*?)</li>", notes)]
    assert shown == printed and len(shown) == 2
    assert "by ISO 2631-1 §6.3 the basic method" in shown[0] and shown[1].startswith("--set eha.inertia_scale=0.5")


def test_report_needs_an_html_path(tmp_path, capsys):
    assert main(["compare", "iso8608_c_72kmh", "--duration", "0.1", "--report", str(tmp_path / "r.txt")]) == 2
    assert "--report" in capsys.readouterr().err and not (tmp_path / "r.txt").exists()


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium): the report's "
                                              "browser test needs it; the HTML-structure test above always runs")
def test_report_renders_in_headless_chromium(report, tmp_path):
    path, _ = report
    flags = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=5000"]
    dom = subprocess.run([*flags, "--dump-dom", path.as_uri()], capture_output=True, text=True, timeout=120).stdout
    rendered = re.search(r'data-images-rendered="(\d+)"', dom)
    total = re.search(r'data-images="(\d+)"', dom)
    assert rendered and total and rendered.group(1) == total.group(1) == "7", dom[:500]
    assert '<table id="metrics">' in dom
    shot = tmp_path / "shot.png"
    subprocess.run([*flags, f"--screenshot={shot}", "--window-size=1200,2400", path.as_uri()], capture_output=True,
                   timeout=120)
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[0] >= 2000 and float(np.std(pixels[..., :3])) > 0.05  # a page, not a blank frame
