"""The budget's table (docs: results/budget): per configuration its worst error ratio to the paper's over the
shells n <= n_max/4 and g, central and with the +2σ bias, for Γ^stat and Γ^dyn, the settings ``--derive`` finds,
and the wall time against the paper's budget — each configuration projected by :func:`fvk.paper.budget.project`
with the step costs of ``--costs`` (committed), so that the table is the same on any machine."""

from __future__ import annotations

import argparse
import contextlib
import io

def _run_cell(c, t_total=None, t_burn=None, max_lag=None):
    T = c["t_meas"] + c["t_burn"] if t_total is None else t_total
    tb = c["t_burn"] if t_burn is None else t_burn
    lag = c["max_lag"] if max_lag is None else max_lag
    return f"T = {T:.3g}, t_burn {tb:g}" + (f", `max_lag` {lag:.3g}" if lag is not None else "")


def rows(path, res) -> list[str]:
    """The configuration's row and its derived settings' rows."""
    c, ref = res["c"], res["ref_hours"]
    w, w2 = res["worst"], res["worst2"]
    lines = [f"| `{path}` ({c['precision']}) | {c['integrator']}, {c['dt']:.3g} | {_run_cell(c)} | "
             f"{w['S0']:.2f} / {w2['S0']:.2f} | {w['gamma_dyn']:.2f} / {w2['gamma_dyn']:.2f} | "
             f"{res['hours']:.2f} h ({res['hours'] / ref:.3f}) |"]
    for d in res["derived"]:
        lines.append(f"| derived from `{path}` ({d['mode']}) | {c['integrator']}, {d['dt']:.3g} | "
                     f"{_run_cell(c, d['t_total'], d['t_burn'], d['max_lag'])} | ≤ 1 | ≤ 1 | "
                     f"{d['hours']:.2f} h ({d['hours'] / ref:.3f}) |")
    return lines


def table(a) -> str:
    """The Markdown table of every configuration of ``a.table_configs``, projected with ``--derive``."""
    from fvk.paper.budget import project

    results = []
    for path in a.table_configs:
        one = argparse.Namespace(**{**vars(a), "config": path, "derive": True, "start_bias": None})
        with contextlib.redirect_stdout(io.StringIO()):
            results.append((path, project(one)))
    refs = sorted(res["ref_hours"] for _, res in results)
    ref = f"{refs[0]:.1f} h" if f"{refs[0]:.1f}" == f"{refs[-1]:.1f}" else f"{refs[0]:.1f}–{refs[-1]:.1f} h"
    out = [f"| configuration | integrator, dt | per run | Γ^stat: worst error ratio, n ≤ n_max/4 (central / +2σ) | "
           f"Γ^dyn (central / +2σ) | {a.cores} cores (/ paper's) |",
           "| --- | --- | --- | --- | --- | --- |",
           f"| paper's budget | eem, 1e-06, double | 10⁷ steps (T = 10) | 1 | 1 | {ref} (1) |"]
    for path, res in results:
        out += rows(path, res)
    sources = "; ".join(f"`{path}`: {res['costs']['source']} (the paper's budget beside it {res['ref_hours']:.1f} h)"
                        for path, res in results)
    return "\n".join(out) + f"\n\nStep costs: {sources}.\n"
