"""One self-contained HTML report: measured against model with the failure windows shaded,
residuals, the candidate ranking, and the error across model versions (from the ledger)."""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from . import ledger


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def save_comparison(path: str | Path, comparison, label: str) -> Path:
    """The arrays a report needs from one comparison (``.npz``) beside its metrics."""
    ev = comparison.evaluation
    arrays = {"grid": ev.target.grid}
    for n in ev.target.names:
        key = n.replace("/", "__")
        arrays[f"observed:{key}"] = ev.target.observed[n]
        arrays[f"model:{key}"] = ev.model[n]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    meta = {"label": label, **comparison.summary()}
    path.with_suffix(".json").write_text(json.dumps(meta, indent=1, default=float))
    return path


def _load(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    meta = json.loads(path.with_suffix(".json").read_text())
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    return meta, arrays


def write_report(out_dir: str | Path, output: str | Path | None = None) -> Path:
    """Build ``report.html`` from the comparisons, diagnosis and ledger in ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    comps = sorted(out_dir.glob("compare-*.npz"), key=lambda p: p.stat().st_mtime)
    if not comps:
        from ..errors import ConfigError

        raise ConfigError("no comparison found (run hydrig compare --out DIR first)",
                          source=str(out_dir))
    loaded = [_load(p) for p in comps]
    diag_path = out_dir / "diagnose.json"
    diag = json.loads(diag_path.read_text()) if diag_path.is_file() else None
    entries = ledger.read(out_dir / "ledger.jsonl")
    parts: list[str] = []
    first_meta, first = loaded[0]
    names = [k.split(":", 1)[1] for k in first if k.startswith("observed:")]
    # 1. measured against each model version, windows of the first shaded
    for key in names:
        name = key.replace("__", "/")
        unit = first_meta["signals"][name]["unit"]
        scale = 1e5 if unit == "bar" else 1.0
        off = 1.01325 if unit == "bar" else 0.0
        fig, (ax, axr) = plt.subplots(2, 1, figsize=(11, 7), sharex=True,
                                      gridspec_kw={"height_ratios": [2, 1]})
        g = first["grid"]
        ax.plot(g, first[f"observed:{key}"] / scale - off, color="k", lw=1.0, label="measured")
        for meta, arr in loaded:
            ax.plot(arr["grid"], arr[f"model:{key}"] / scale - off, lw=1.0,
                    label=f"model: {meta['label']} (error {meta['error']:.3g})")
            axr.plot(arr["grid"], (arr[f"observed:{key}"] - arr[f"model:{key}"]) / scale, lw=0.8,
                     label=meta["label"])
        for w in first_meta.get("failure_windows", []):
            if w["signal"] == name:
                for a in (ax, axr):
                    a.axvspan(w["t_start"], w["t_end"], color="tab:red", alpha=0.15)
        ax.set_ylabel(f"{name} [{unit}{' gauge' if unit == 'bar' else ''}]")
        axr.set_ylabel(f"residual [{unit}]")
        axr.set_xlabel("time [s]")
        for a in (ax, axr):
            a.grid(True, alpha=0.3)
            a.legend(fontsize=8, loc="best")
        ax.set_title(f"{name}: measured against the model (failure windows of the first "
                     "model shaded)")
        fig.tight_layout()
        parts.append(f'<img src="{_png(fig)}" alt="{html.escape(name)}">')
    # 2. failure windows table
    rows = "".join(
        f"<tr><td>{html.escape(w['signal'])}</td><td>{w['t_start']:.3f}–{w['t_end']:.3f}</td>"
        f"<td>{html.escape(w['phase'])}</td><td>{w['rms']:.4g} {w['unit']}</td>"
        f"<td>{w['noise_floors']:.3g}</td><td>{html.escape(w['signature']['text'])}</td></tr>"
        for w in first_meta.get("failure_windows", []))
    parts.append("<h2>Where the first model fails</h2><table><tr><th>signal</th><th>time [s]"
                 "</th><th>phase</th><th>RMS</th><th>noise floors</th><th>signature</th></tr>"
                 f"{rows or '<tr><td colspan=6>no failure window</td></tr>'}</table>")
    # 3. the ranking
    if diag:
        rk = diag["ranking"]
        fig, ax = plt.subplots(figsize=(11, 0.35 * len(rk) + 1.5))
        ax.barh([r["effect"] for r in rk][::-1], [r["error_after"] for r in rk][::-1],
                color=["tab:green" if i == 0 else "tab:gray" for i in range(len(rk))][::-1])
        ax.axvline(diag["error_before"], color="tab:red", ls="--", label="without any")
        ax.axvline(1.0, color="k", ls=":", label="noise floor")
        ax.set_xscale("log")
        ax.set_xlabel("held-out error after fitting [noise floors]")
        ax.legend(fontsize=8)
        form = " + ".join(f["effect"] for f in diag.get("model_form") or [])
        ax.set_title("Which effect is missing: each candidate fitted, ranked on held-out data"
                     + (f" (on top of the model form: {form})" if form else ""))
        fig.tight_layout()
        rows = "".join(
            f"<tr><td>{i + 1}</td><td>{html.escape(r['effect'])}</td>"
            f"<td>{r['error_after']:.4g}</td><td>{r['error_removed_percent']:.1f} %</td>"
            f"<td>{html.escape(json.dumps(r['params']))}</td>"
            f"<td>{html.escape(json.dumps(r.get('uncertainty', {})))}</td>"
            f"<td>{html.escape(r['explanation'])}</td></tr>" for i, r in enumerate(rk))
        form_rows = "".join(
            f"<li>{html.escape(f['effect'])}: {html.escape(json.dumps(f['params']))} "
            f"({html.escape(f['explanation'])})</li>" for f in diag.get("model_form") or [])
        parts.append(f"<h2>Diagnosis: {html.escape(diag['verdict'])}</h2><p>"
                     f"{html.escape(diag['summary'])}</p>"
                     + (f"<p>Model form (structural: every rig's hoses have it; reported apart "
                        f"from the missing effects, which are ranked on top of it):</p><ul>"
                        f"{form_rows}</ul>" if form_rows else "")
                     + f"<img src=\"{_png(fig)}\">"
                     "<table><tr><th>#</th><th>effect</th><th>error after</th><th>removed</th>"
                     f"<th>fitted</th><th>± (1 sd)</th><th>physics</th></tr>{rows}</table>")
        steps = diag.get("selection_steps") or []
        if steps:
            rows = "".join(
                f"<tr><td>{html.escape(st['effects'])}</td><td>{st['error_before']:.4g} &rarr; "
                f"{st['error_after']:.4g}</td><td>{100 * st['part_score']:.0f} % "
                f"(&le; {100 * st['part_score_upper']:.0f} %)</td>"
                f"<td>{100 * st['gain']:.0f} %</td>"
                f"<td>{'kept' if st['significant'] else 'not kept'}</td>"
                f"<td>{html.escape(st.get('note', ''))}</td></tr>" for st in steps)
            parts.append("<h3>Forward selection</h3><table><tr><th>effects</th><th>held-out "
                         "error [nf]</th><th>error left per part (95 %)</th><th>squared error "
                         f"removed</th><th>decision</th><th>note</th></tr>{rows}</table>")
        mm = diag.get("mismatch") or {}
        if mm.get("windows"):
            rows = "".join(
                f"<tr><td>{html.escape(w['signal'])}</td><td>{w['t_start']:.3f}-"
                f"{w['t_end']:.3f}</td><td>{html.escape(w['phase'])}</td>"
                f"<td>{w['noise_floors']:.3g}</td><td>{html.escape(w['status'])}</td>"
                f"<td>{html.escape(w.get('kind', ''))}</td></tr>" for w in mm["windows"])
            parts.append(
                f"<h3>What is left: {mm['error']:.4g} noise floors "
                f"({mm['error_in_line_transients']:.4g} in the line transients, "
                f"{mm['error_elsewhere']:.4g} elsewhere)</h3><table><tr><th>signal</th>"
                "<th>time [s]</th><th>phase</th><th>noise floors</th><th>status</th>"
                f"<th>kind</th></tr>{rows}</table>")
    if diag:
        parts += _beyond_parts(diag, out_dir, plt)
    # 4. the ledger
    errs = [e for e in entries if e.get("kind") == "compare"]
    if errs:
        fig, ax = plt.subplots(figsize=(11, 3.5))
        labels = [", ".join(e["enabled_effects"]) or "(none)" for e in errs]
        ax.plot(range(len(errs)), [e["error"] for e in errs], "o-")
        ax.set_yscale("log")
        ax.axhline(1.0, color="k", ls=":", label="noise floor")
        ax.set_xticks(range(len(errs)), [f"{i + 1}: {lab}" for i, lab in enumerate(labels)],
                      rotation=15, ha="right", fontsize=8)
        ax.set_ylabel("error [noise floors]")
        ax.set_title("The error across model versions (error ledger)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        parts.append(f"<h2>The error ledger</h2><img src=\"{_png(fig)}\">")
    css = ("body{font-family:sans-serif;max-width:1150px;margin:auto}table{border-collapse:"
           "collapse;font-size:13px}td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}"
           "img{max-width:100%}")
    # 5. recorded runs: how their time base was put on the logger's
    rows = "".join(
        f"<tr><td>{html.escape(meta['label'])}</td><td>{a['offset_s']:+.6f}</td>"
        f"<td>{a['drift_ppm']:+.2f}</td><td>{html.escape(a['model_clock'])}</td>"
        f"<td>{html.escape(a['method'])}</td><td>"
        f"{html.escape(', '.join(f'{k} <- {v}' for k, v in a['topics'].items()))}</td></tr>"
        for meta, _ in loaded if (a := meta.get("alignment")))
    if rows:
        parts.append("<h2>Recorded runs: the bag's time base on the logger's</h2><p>model time "
                     "= offset + logger time x (1 - drift); drift: how much faster the "
                     "logger's clock runs than the bag's</p><table><tr><th>run</th><th>offset "
                     "[s]</th><th>drift [ppm]</th><th>bag clock</th><th>found by</th><th>"
                     f"topics</th></tr>{rows}</table>")
    title = f"Model against measurement: {first_meta['measured']}"
    doc = (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
           f"</title><style>{css}</style></head><body><h1>{html.escape(title)}</h1>"
           f"<p>config: {html.escape(first_meta['config'])}; error "
           f"{first_meta['error']:.4g} noise floors ({html.escape(first_meta['error_unit'])})"
           "</p>" + "".join(f"<p>note: {html.escape(str(n))}</p>"
                            for n in first_meta.get("notes", []))
           + "".join(parts) + "</body></html>")
    output = Path(output) if output else out_dir / "report.html"
    output.write_text(doc, encoding="utf-8")
    return output


def _beyond_parts(diag: dict[str, Any], out_dir: Path, plt) -> list[str]:
    """The proposed term (residual force/flow with the fitted terms) and the advice (the
    recommended test run simulated with each look-alike effect)."""
    out: list[str] = []
    prop = diag.get("proposal")
    npz = out_dir / "proposed.npz"
    if prop is not None:
        rows = "".join(f"<tr><td>{html.escape(t['equation'])}</td><td>{html.escape(t['words'])}"
                       "</td></tr>" for t in prop["terms"])
        head = (f"<h2>Proposed term: {html.escape(str(prop['effect']))}</h2><p>error "
                f"{prop['error_before']:.4g} &rarr; "
                + (f"{prop['error_after']:.4g}" if prop["error_after"] is not None else "-")
                + f" noise floors with it; plug-in file {html.escape(str(prop['plugin']))}"
                "</p>" + "".join(f"<p>note: {html.escape(n)}</p>" for n in prop["notes"]))
        rows = rows or "<tr><td colspan=2>none kept</td></tr>"
        out.append(head + f"<table><tr><th>equation</th><th>in words</th></tr>{rows}</table>")
        if npz.is_file():
            with np.load(npz) as z:
                a = {k: z[k] for k in z.files}
            fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
            for ax, tg, scale, unit in zip(axes, ("force", "flow_a", "flow_b"),
                                           (1.0, 6e4, 6e4), ("N", "L/min", "L/min"),
                                           strict=True):
                m = a[f"{tg}_valid"].astype(bool)
                y = np.where(m, a[tg], np.nan) * scale
                band = a[f"{tg}_band"] * scale
                ax.fill_between(a["t"], -3 * band, 3 * band, color="0.85", label="3 sigma band")
                ax.plot(a["t"], y, lw=0.8, color="k", label="unexplained")
                ax.plot(a["t"], np.where(m, a[f"{tg}_fit"], np.nan) * scale, lw=1.0,
                        color="tab:red", label="proposed terms (the regression's values)")
                ax.set_ylabel(f"{tg.replace('_', ' ')} [{unit}]")
                ax.grid(True, alpha=0.3)
                ax.legend(fontsize=8, loc="best")
            axes[0].set_title("What the model does not explain: force on the rod (+ extending) "
                              "and flow leaving each chamber")
            axes[-1].set_xlabel("time [s]")
            fig.tight_layout()
            out.append(f'<img src="{_png(fig)}" alt="residual force and flow">')
    for i, adv in enumerate(diag.get("advice") or []):
        rows = "".join(
            f"<tr><td>{html.escape(r['run'])}</td><td>{html.escape(r['what'])}</td><td>"
            + ("-" if r["separation"] is None else f"{r['separation']:.3g}") + "</td></tr>"
            for r in adv["runs"])
        out.append(f"<h2>Advice: {html.escape(' vs '.join(adv['pair']))}</h2><p>"
                   f"{html.escape(adv.get('text', ''))}</p><table><tr><th>test run</th><th>"
                   f"what</th><th>separation [noise floors]</th></tr>{rows}</table>")
        path = out_dir / f"advice-{i}.npz"
        if path.is_file():
            with np.load(path) as z:
                a = {k: z[k] for k in z.files}
            names = [k.split(":", 1)[1] for k in a if k.startswith("a:")]
            fig, axes = plt.subplots(len(names), 1, figsize=(11, 2.8 * len(names) + 0.5),
                                     sharex=True, squeeze=False)
            for ax, key in zip(axes[:, 0], names, strict=True):
                unit_bar = "port" in key
                sc, off = (1e5, 1.01325) if unit_bar else (1.0, 0.0)
                for side, lab in (("a", adv["pair"][0]), ("b", adv["pair"][1])):
                    ax.plot(a["t"], a[f"{side}:{key}"] / sc - off, lw=1.0, label=lab)
                ax.set_ylabel(key.replace("__", "/") + (" [bar gauge]" if unit_bar else ""))
                ax.grid(True, alpha=0.3)
                ax.legend(fontsize=8)
            axes[0, 0].set_title(f"Recommended test run '{adv.get('recommended')}' simulated "
                                 "with each effect at its fitted values")
            axes[-1, 0].set_xlabel("time [s]")
            fig.tight_layout()
            out.append(f'<img src="{_png(fig)}" alt="advice">')
    return out
