"""The comparison report: one self-contained HTML file (figures embedded as PNG data, no network
needed to view it). I/O only: the numbers come from the runs, the figures from ``plots``."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from .metrics import metric_names, priced
from .scenario import variant_kind
from .signals import SUFFIXES

# The table's rows: the headline figures first, then every other numeric metric of the runs.
HEADLINE = ("body_accel_wk_rms", "body_accel_rms", "body_accel_vdv", "suspension_travel_rms", "suspension_travel_max",
            "tyre_load_rms", "power_mean_w", "energy_electrical_j", "current_limit_time_fraction",
            "winding_temperature_peak_c")


def _fmt(value: float) -> str:
    return f"{value:.4g}"


def metric_table(metrics: dict[str, dict[str, float]], baseline: str | None = "passive") -> str:
    """HTML table: a row per metric, a column per variant, with the change against ``baseline``."""
    names = list(metrics)
    keys = [k for k in HEADLINE if any(k in m for m in metrics.values())]
    keys += sorted({k for m in metrics.values() for k, v in m.items() if isinstance(v, float)} - set(keys))
    ref = metrics.get(baseline) if baseline in metrics else None
    head = "".join(f"<th>{html.escape(n)}</th>" for n in names)
    rows = []
    for key in keys:
        cells = []
        for n in names:
            value = metrics[n].get(key)
            if not isinstance(value, float) or not priced(variant_kind(n), key):
                cells.append("<td>–</td>")
                continue
            change = ""
            if ref is not None and n != baseline and isinstance(ref.get(key), float) and ref[key] != 0.0:
                change = f" <span class=change>({100 * (value / ref[key] - 1):+.1f} %)</span>"
            cells.append(f"<td>{_fmt(value)}{change}</td>")
        rows.append(f"<tr><th scope=row>{html.escape(key)}</th>{''.join(cells)}</tr>")
    labels = "".join(f"<td>{html.escape(str(metrics[n].get('comfort_label', '')))}</td>" for n in names)
    rows.append(f"<tr><th scope=row>comfort_label</th>{labels}</tr>")
    note = f" (in brackets: against {html.escape(baseline)})" if ref is not None else ""
    return (f"<table id=metrics><caption>Metrics, SI units{note}</caption><thead><tr><th>metric</th>{head}</tr>"
            f"</thead><tbody>{''.join(rows)}</tbody></table>")


def render(title: str, metrics: dict[str, dict[str, float]], figures: dict[str, bytes], scenario_text: str,
           facts: str, notes: list[str] = ()) -> str:
    """The report's HTML; ``notes``: what the run's figures do not say by themselves (the command
    line's notes), shown under the table."""
    images = "".join(
        f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,{base64.b64encode(png).decode()}'>"
        f"<figcaption>{html.escape(name)}</figcaption></figure>" for name, png in figures.items())
    # Once loaded, the page counts the images that decoded (a headless browser's test reads it).
    script = ("window.addEventListener('load',()=>{const i=[...document.images];"
              "document.body.dataset.imagesRendered=i.filter(x=>x.complete&&x.naturalWidth>0).length;"
              "document.body.dataset.images=i.length;});")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
             "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;padding:3px 8px;"
             "text-align:right}th[scope=row]{text-align:left;font-weight:normal;font-family:monospace}"
             ".change{color:#666}figure{margin:1.5em 0}img{max-width:100%}pre{background:#f6f6f6;padding:1em;"
             "overflow-x:auto}")
    said = ("<ul id=notes>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>") if notes else ""
    return (f"<!doctype html><html lang=en><head><meta charset=utf-8><title>{html.escape(title)}</title>"
            f"<style>{style}</style><script>{script}</script></head><body><h1>{html.escape(title)}</h1>"
            f"<p>{html.escape(facts)}</p>{metric_table(metrics)}{said}<h2>Traces</h2>{images}"
            f"<h2>Scenario</h2><pre id=scenario>{html.escape(scenario_text)}</pre></body></html>")


def write_report(path: Path, title: str, results: dict, scenario_text: str, stroke_half_m: float, model: str,
                 facts: str, notes: list[str] = ()) -> None:
    """Write the report of ``results`` (variant → result with traces) to ``path``, with ``notes``."""
    from .plots import report_figures

    figures = report_figures(results, stroke_half_m, list(SUFFIXES[model]))
    metrics = {n: {k: v for k, v in r.metrics.items() if k in metric_names(model, True) or k == "comfort_label"}
               for n, r in results.items()}
    path.write_text(render(title, metrics, figures, scenario_text, facts, notes), encoding="utf-8")
