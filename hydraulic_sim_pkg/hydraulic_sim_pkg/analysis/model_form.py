"""Structural effects reported apart from the missing effects.

A *structural* effect (``Effect.structural``: the hoses' laminar wall friction,
``line_friction``) is model form that every rig has and a lossless line model lacks on any
rig. When the forward selection chooses one, it is a correction of the model's form, not the
physical effect the user is looking for: on data from distributed hoses with wall friction it
removes ~90 % of the error whatever else is missing, and it leads the first ranking (made
against a baseline whose error the missing hose losses dominate) on every such run. So the
diagnosis reports it as ``model_form`` and ranks the missing effects as they were screened
*on top of it* (the selection's next round: every other candidate refitted together with
the structural effect), which is the ranking a user with hose losses in the model would see.
The first ranking against the baseline stays in ``first_ranking``. The reported ranking
leads with the selected effects (:func:`reported`).

With nothing but structural effects selected, "explained" becomes *no effect found*: the
model lacks the hoses' losses (said in the summary, and ``--apply`` writes them), and no
missing effect is claimed. "partly explained" and "not in library" (a force that no line loss
gives, ``force_balance.structural_remainder``) stay: something else is missing as well.
"""

from __future__ import annotations

from typing import Any

from ..physics.effects import registry
from .candidate import Candidate, _resolved, fmt_values
from .selection import _entry


def is_structural(effect: str) -> bool:
    """True when every effect of ``effect`` (``"a+b"``) is structural."""
    return all(registry.get(n).structural for n in effect.split("+"))


def alone_starts(joint: list[Candidate], current: Candidate,
                 alone: dict[str, dict[str, Any]], cfg: Any, log=None) -> None:
    """On top of a structural selection (``current``, :func:`is_structural`), each
    candidate of ``joint`` (``"current+X"``) also starts from ``X``'s own fit alone (its
    first-round result in ``alone``) with the structural effect's knobs back at the
    config's values (the configured hoses' laminar resistance): a point of its global
    stage (``Candidate.hints``; ``_Fit.hint_search``).

    Fitted alone, the structural effect takes up what the missing effect does to the
    same signals where it can: moc data, seed 13, a pump slip of 0.916: the hoses'
    resistance alone fitted 3.5 times the laminar value (the rod slower in both
    directions), chosen first as the model form; the slip's global stage on top of it,
    with that resistance held, and the least squares from its best point ended at
    resistance 3.45 and the slip at 0.918, leaving 215 noise floors held out against the
    slip's 107 alone, and the exchange replaced the hoses' friction by a valve overlap.
    """
    if not is_structural(current.effect):
        return
    structural = current.effect.split("+")
    for c in joint:
        new = c.effect.split("+")[-1]
        res = alone.get(new) or {}
        params = res.get("params") or {}
        names = [k.name for k in c.knobs]
        point = {f"{new}:{p}": float(v) for p, v in params.items() if f"{new}:{p}" in names}
        if not point:
            continue
        for name in names:
            owner, _, param = name.rpartition(":")
            if owner in structural and not param.endswith("]"):
                point[name] = float(_resolved(owner, {}, cfg)[param])
        c.hints = [*c.hints, point]
        if log is not None:
            log(f"alone start {c.effect:30s} {fmt_values(point)}")


def beside_entry(res: dict[str, Any], prefix: str, error_before: float) -> dict[str, Any]:
    """A ranking row of a fit ``prefix+X`` (``X`` screened on top of the structural
    effects ``prefix``) as ``X``'s row: its own parameters; the structural ones refitted with
    it in ``model_form``; errors against what ``prefix`` alone leaves (``error_before``)."""
    row = _entry(res, error_before)
    name = res["effect"][len(prefix) + 1:]

    def own(d: dict[str, Any]) -> dict[str, Any]:
        return {k.split(":", 1)[1]: v for k, v in d.items() if k.startswith(name + ":")}

    row["model_form"] = {k: v for k, v in row["params"].items() if not k.startswith(name + ":")}
    row["effect"] = name
    row["params"] = own(row["params"])
    row["uncertainty"] = own(row["uncertainty"])
    row["at_bound"] = [k.split(":", 1)[1] if k.startswith(name + ":") else k
                       for k in row["at_bound"]]
    if "params_applied" in row:
        row["params_applied"] = own(row["params_applied"])
    eff = registry.get(name)
    row["explanation"], row["signature"] = eff.explanation, eff.signature
    return row


def missing_ranking(first: list[dict[str, Any]], structural: list[str],
                    beside: tuple[str, list[dict[str, Any]], float] | None
                    ) -> list[dict[str, Any]]:
    """The missing effects, best first: the round screened on top of the selected
    structural effects ``structural`` (``beside``: their combined name, that round's fits in
    its order, the held-out error they leave), when the selection chose them first, then the
    first ranking's other rows; else the first ranking without them."""
    rows: list[dict[str, Any]] = []
    if beside is not None and set(beside[0].split("+")) == set(structural):
        prefix, fits, err = beside
        rows = [beside_entry(r, prefix, err) for r in fits
                if r["effect"].startswith(prefix + "+") and "params" in r]
    named = {r["effect"] for r in rows}
    return rows + [r for r in first if r["effect"] not in named
                   and not is_structural(r["effect"])]


def reported(rows: list[dict[str, Any]], selected: list[dict[str, Any]]
             ) -> list[dict[str, Any]]:
    """The ranking as the diagnosis reports it: the selected missing effects first, in the
    order the forward selection chose them (its tests are the diagnosis' answer; a ranking
    led by another candidate would contradict the verdict), then the candidates whose fit
    lowers the held-out error, then those whose fit raises it (they explain nothing: an oil
    temperature fitted to a lag's error can lead the part score and still raise the held-out
    error by a third), each group in its order."""
    names = [s["effect"] for s in selected]
    chosen = sorted((r for r in rows if r["effect"] in names),
                    key=lambda r: names.index(r["effect"]))
    rest = [r for r in rows if r["effect"] not in names]
    return (chosen + [r for r in rest if r["error_after"] < r["error_before"]]
            + [r for r in rest if not r["error_after"] < r["error_before"]])


def verdict_apart(verdict: str, summary: str, selected: list[dict[str, Any]],
                  e_before_held: float, error_after: float | None
                  ) -> tuple[str, str, list[dict[str, Any]], list[dict[str, Any]]]:
    """``(verdict, summary, missing, model_form)``: the selected effects split into the
    missing ones and the structural ones, and the verdict once more (module doc)."""
    form = [s for s in selected if registry.get(s["effect"]).structural]
    missing = [s for s in selected if not registry.get(s["effect"]).structural]
    if not form:
        return verdict, summary, missing, form
    what = " + ".join(s["effect"] for s in form)
    fitted = "; ".join(f"{s['effect']} " + ", ".join(f"{k} {v:.3g}"
                                                     for k, v in s["params"].items())
                       for s in form)
    note = (f"model form: the model lacks {what} ({fitted}; "
            + "; ".join(s["explanation"] for s in form)
            + "), which every rig's hoses have; it is reported apart from the missing "
            "effects, and the missing effects are ranked on top of it")
    if missing or verdict != "explained":
        return verdict, f"{summary}; {note}", missing, form
    after = f" to {error_after:.3g}" if error_after is not None else ""
    return ("no effect found",
            f"no missing effect found: {note}. With it the held-out error falls from "
            f"{e_before_held:.3g}{after} noise floors and what is left is structural "
            "mismatch (in the line transients after valve switchings and end stops, "
            "numerical, or within the model form's share of the signals' levels: see "
            f"`mismatch`); enable {what} in the config (`hydrig diagnose --apply` writes "
            "it)", missing, form)
