"""After a diagnosis: the proposed term and the experiment advice, for the CLI and report.

``beyond`` runs :func:`propose.propose` (the residual's sparse regression, written as a
plug-in and compared again, the comparison saved and entered in the error ledger) and
:func:`identifiability.identifiability` with :func:`advise.advise` (look-alike candidates and
the test run that separates them), and saves the arrays the HTML report plots
(``proposed.npz``, ``advice-<i>.npz``). It returns the ``proposed_terms``, ``proposal``,
``identifiability`` and ``advice`` entries of ``hydrig diagnose --json``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _fitted(fit, r, target: str) -> np.ndarray:
    from .propose import column

    out = np.zeros(r.t.shape)
    sel = np.ones(r.t.shape, bool)
    for t in fit.terms:
        out += t.coef * column(target, t.kind, t.shape, r, sel)
    return out


def beyond(diag, measured, out: Path, compare_options, propose: bool, advise: bool
           ) -> dict[str, Any]:
    from . import ledger
    from .report import save_comparison

    result: dict[str, Any] = {"proposed_terms": None, "advice": None}
    base = diag.baseline
    if propose:
        from .propose import TARGETS
        from .propose import propose as run_propose
        from .residual import residuals

        start = base
        if diag.chosen:  # what the selected effects leave is what is still missing
            from .compare import compare
            from .diagnose import parts
            from .evaluation import SHIFT, _values

            cfg = base.evaluation.target.config
            for name, params in parts(diag.chosen["effect"], {
                    k: v for k, v in _values(diag.chosen).items() if k != SHIFT}, cfg).items():
                cfg = cfg.with_effect(name, True, **params)
            start = compare(measured, cfg, compare_options)
        prop = run_propose(start, out, compare_options=compare_options)
        result["proposal"] = prop.as_dict()
        result["proposed_terms"] = [t.as_dict() for t in prop.terms]
        r = residuals(start)
        arrays = {"t": r.t, "x": r.x, "v": r.v}
        for tg in TARGETS:
            arrays[tg] = getattr(r, tg)
            arrays[f"{tg}_band"] = getattr(r, f"{tg}_band")
            arrays[f"{tg}_fit"] = _fitted(prop.fits[tg], r, tg)
            arrays[f"{tg}_valid"] = r.force_valid if tg == "force" else r.flow_valid
        np.savez_compressed(out / "proposed.npz", **arrays)
        if prop.comparison is not None:
            comp = prop.comparison
            save_comparison(out / f"compare-{comp.metrics['config_hash']}.npz", comp,
                            f"with {prop.name} (proposed)")
            ledger.append(out / "ledger.jsonl", "compare", ledger.compare_record(comp.metrics))
    if advise:
        from .advise import advise as run_advise
        from .identifiability import identifiability

        first = diag.first_ranking or diag.ranking  # (each fitted alone on the baseline)
        fits = [(r["effect"], r.get("params_applied", r["params"])) for r in first
                if "+" not in r["effect"]]
        ident = identifiability(base, fits, at_bound={r["effect"]: r.get("at_bound", [])
                                                      for r in first})
        result["identifiability"] = ident.as_dict()
        advice = run_advise(base, ident, out)
        for i, a in enumerate(advice):
            tr = a.pop("_traces", None)
            if tr is not None:
                np.savez_compressed(out / f"advice-{i}.npz", t=tr["t"], **{
                    f"a:{n.replace('/', '__')}": v for n, v in tr["a"].items()}, **{
                    f"b:{n.replace('/', '__')}": v for n, v in tr["b"].items()})
        result["advice"] = advice
    return result


def print_beyond(result: dict[str, Any]) -> None:
    prop = result.get("proposal")
    if prop is not None:
        if prop["terms"]:
            print(f"proposed term ({prop['effect']}): error {prop['error_before']:.4g} -> "
                  f"{prop['error_after']:.4g} noise floors with it")
            for t in prop["terms"]:
                print(f"    {t['equation']}\n      {t['words']}")
            print(f"  plug-in: {prop['plugin']}; config: {prop['config']}\n  keep it: "
                  f"HYDRIG_EFFECT_FILES={prop['plugin']} hydrig compare --config "
                  f"{prop['config']} ...")
        else:
            print("proposed term: none (" + "; ".join(prop["notes"]) + ")")
    ident = result.get("identifiability")
    if ident is not None:
        for c in ident["candidates"]:
            if c["unidentified"]:
                print(f"  {c['effect']}: this run does not identify "
                      f"{', '.join(c['unidentified'])}")
        if not ident["indistinguishable"]:
            print("advice: this run tells the leading candidates apart (no look-alike pair)")
    for a in result.get("advice") or []:
        print("advice: " + a.get("text", f"{a['pair']}: no test run could be simulated"))
        for r in a["runs"]:
            sep = r["separation"]
            print(f"    {r['run']:22s} {'-' if sep is None else f'{sep:10.3g}'} noise floors"
                  f"  {r['what']}")
        if "config" in a:
            print(f"  its config: {a['config']}")
