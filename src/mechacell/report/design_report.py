"""``report.html`` of ``mechacell design``: one self-contained page for one machine's
tool point and the device on it."""

from __future__ import annotations

import html
import tempfile
from pathlib import Path

import numpy as np

from ..modal.shapes import ShapeFit
from ..scenarios.pipeline import LIMITS
from .figures import plt
from .html import CSS, html_figure, html_table

__all__ = ["render_design_report", "plot_containment", "design_files"]


def plot_containment(design):
    """The loop's linear containment against frequency, the tooth-passing harmonics of
    the budgeted cut marked."""
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.semilogx(design.freqs_hz, 100 * design.containment, lw=1.2)
    for line in design.budget.lines:
        ax.axvline(line.freq_hz, color="C3", ls=":", lw=1)
    ax.axhline(0, color="0.4", lw=0.8)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("containment [%]")
    ax.set_ylim(max(-100, ax.get_ylim()[0]), 100)
    ax.grid(alpha=0.3, which="both")
    ax.set_title(f"{design.controller}: containment of the {design.contained} (dotted: "
                 "the cut's tooth-passing harmonics)")
    fig.tight_layout()
    return fig


def _usage(pct) -> str:
    """A limit's usage in a table cell ("–" where the limit is not budgeted)."""
    return "–" if pct is None else f"{pct:.0f}"


def _shapes(fit) -> str:
    """A tap test at several points: the modes' shapes there and each point's fit."""
    if not isinstance(fit, ShapeFit):         # one driving point: no shapes to show
        return ""
    errors = ", ".join(f"{p} {100 * e:.1f} %" for p, e in fit.fit_errors.items())
    return (f"<p>Mode shapes at {', '.join(fit.points)} per unit motion at {fit.reference} "
            f"(the hammer's point; in brackets the shape's complexity where it shows); "
            f"each point's fit error with the common poles: {errors}</p>"
            + html_table(["freq [Hz]"] + list(fit.points), fit.shape_rows()))


def render_design_report(design, version: str) -> str:
    """The page's HTML (the caller writes it, atomically)."""
    from .chatter_figures import plot_lobes
    from .modal_figures import plot_modal_fit

    d = design.as_dict()
    parts = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        fit_parts = []
        for i, fit in enumerate(design.fits):
            rows = [[f"{m.freq_hz:.5g}", f"{100 * m.damping:.3g}", f"{m.mass_kg:.4g}",
                     f"{m.mass_kg * (2 * np.pi * m.freq_hz) ** 2 / 1e6:.4g}",
                     f"{100 * m.presence:.0f} %"] for m in fit.modes]
            fit_parts.append(
                f"<p>{html.escape(fit.frf.name)} ({fit.frf.direction or 'x'}), "
                f"{fit.frf.n_averages} hit(s), {fit.frf.freq_hz[0]:.5g}–"
                f"{fit.frf.freq_hz[-1]:.5g} Hz, fit error {100 * fit.fit_error:.2f} %</p>"
                + html_table(["freq [Hz]", "damping [%]", "modal mass [kg]", "stiffness [N/µm]",
                          "stable in"], rows)
                + _shapes(fit)
                + "".join(f"<p class=\"note\">{html.escape(n.text)}</p>"
                          for n in fit.frf.notes + fit.notes)
                + html_figure(plot_modal_fit(fit), "stabilisation diagram and the modal model "
                          "against the measured FRF", tmp, f"fit{i}"))
        parts.append(f"<section><h2>The {design.measured}, measured</h2>" + "".join(fit_parts)
                     + "</section>")
        parts.append(
            "<section><h2>The device on it</h2>"
            + html_table(["quantity", "value"], [[html.escape(k), html.escape(v)]
                                             for k, v in design.device_rows(d["device"])])
            + html_figure(plot_containment(design), "linear containment of the designed loop",
                      tmp, "containment") + "</section>")
        if d["sizing"] is not None:
            sz = d["sizing"]
            opt = sz.get("passive_optimum")     # where the device has one (the spindle's)
            flex = any("flexure_n_per_um" in c for c in sz["candidates"])
            rows = [[html.escape(c["actuator"]), html.escape(c["amplifier"]),
                     f"{c['mass_kg']:g}"]
                    + ([f"{c['flexure_n_per_um']:.3g}"] if flex else [])
                    + [_usage(c["usage_pct"].get(k)) for k in LIMITS]
                    + ["✓" if max(c["usage_pct"].values()) <= sz["max_usage_pct"] else ""]
                    for c in sz["candidates"]]
            pick = sz["chosen"]
            parts.append(
                "<section><h2>Sizing</h2><p>"
                + ("" if opt is None else
                   f"Den Hartog's passive optimum for this primary: "
                   f"{opt['absorber_mass_kg']:.3g} kg tuned to {opt['tuned_hz']:.3g} Hz, "
                   f"{opt['stiffness_n_per_m'] / 1e6:.3g} N/µm, damping ratio "
                   f"{opt['damping_ratio']:.3g}. ")
                + f"Every candidate budgeted at the target "
                f"containment; ✓: every limit below {sz['max_usage_pct']:.0f} %.</p>"
                + (f"<p class=\"ok\">chosen: {html.escape(pick['actuator'])} + "
                   f"{html.escape(pick['amplifier'])}, {pick['mass_kg']:g} kg"
                   + (f", {pick['flexure_n_per_um']:.3g} N/µm flexures"
                      if "flexure_n_per_um" in pick else "") + "</p>" if pick
                   else '<p class="failed">no candidate fits</p>')
                + html_table(["stack", "amplifier", "mass [kg]"]
                         + (["flexures [N/µm]"] if flex else [])
                         + ["stroke [%]", "voltage [%]", "current [%]", "rms current [%]",
                            "step current [%]", "force [%]", "tension [%]", "fits"], rows)
                + "</section>")
        b = d["budget"]
        rows = [[f"{x['freq_hz']:g}", f"{x['force_n']:.3g}", f"{c:.0f}",
                 f"{x['elongation_um']:.3g}", f"{x['voltage_v']:.3g}",
                 f"{x['current_ma']:.3g}", f"{x['step_v']:.3g}", f"{x['stack_force_n']:.3g}"]
                for x, c in zip(b["lines"], b["containment_pct"], strict=True)]
        use = "".join(
            f'<li class="{"failed" if u > 100 else "ok"}">{html.escape(k)}: {u:.0f} % of '
            f"the limit{' (beyond it: the device will hit it)' if u > 100 else ''}</li>"
            for k, u in b["usage_pct"].items())
        cut = d["cut"]
        parts.append(
            f"<section><h2>Budget at {cut['rpm']:g} rpm, {cut['depth_mm']:g} mm "
            f"({html.escape(cut['process'])}, {cut['teeth']} teeth)</h2>"
            + html_table(["Hz", "force [N]", "contained [%]", "elongation [µm]", "voltage [V]",
                      "current [mA]", "step per sample [V]", "stack force [N]"], rows)
            + f"<ul>{use}</ul></section>")
        lob = d["lobes"]
        conf = lob["configurations"]
        rows = [[html.escape(k), f"{v['min_critical_depth_mm']:.4g}",
                 f"{v['best_pocket']['depth_mm']:.4g} mm at {v['best_pocket']['rpm']:.0f} rpm"]
                for k, v in conf.items()]
        gtxt = next(iter(lob["gain"].values()))     # a design has one active configuration
        parts.append(
            f"<section><h2>Stability lobes ({html.escape(lob['method'])})</h2>"
            + html_table(["configuration", "lowest critical depth [mm]", "best pocket"], rows)
            + ("<p>active and passive both stable to the cap</p>" if gtxt is None else
               f"<p>active over passive: ×{gtxt:.3g}</p>")
            + html_figure(plot_lobes(design.gain.lobes, "lobes: device absent, passive, active"),
                      "stability lobes (stable below each curve)", tmp, "lobes")
            + "</section>")
    parts.append("<section><h2>Notes</h2><ul>" + "".join(
        f"<li>{html.escape(n)}</li>" for n in d["notes"]) + "</ul></section>")
    return (f"<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>mechacell design: {html.escape(design.structure.name)}</title>"
            f"<style>{CSS}</style></head><body><main><h1>mechacell {html.escape(version)}: "
            f"{html.escape(design.title)} on {html.escape(design.structure.name)}</h1>"
            + "\n".join(parts) + "</main></body></html>")


def design_files(design, version: str, result: dict | None = None,
                 source: str = "") -> dict[str, str]:
    """The texts of ``design spindle|awh``'s files, by name: ``structure.toml`` and
    ``device.toml`` (which the other commands read), ``design.json`` (``result``, or the
    design's numbers) and ``report.html``. ``source`` names the measurement in the
    files' comments."""
    import json

    from ..structures import structure_toml

    cut = design.as_dict()["cut"] if result is None else result["cut"]
    where = f" for {source}" if source else ""
    return {
        "structure.toml": structure_toml(
            design.structure, [f"modal model{where}, from mechacell {design.command}"]),
        "device.toml": design.device_toml(
            [f"{design.title} sized by mechacell {design.command}{where}",
             f"  at {cut['rpm']:g} rpm, {cut['depth_mm']:g} mm ({design.structure_role})"]),
        "design.json": json.dumps(design.as_dict() if result is None else result,
                                  indent=2, default=float),
        "report.html": render_design_report(design, version)}
