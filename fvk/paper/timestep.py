"""The time-step bias of S(0) and Γ^dyn per lattice, integrator and dt, from the committed error study
(``results/studies/error_vs_runtime.nc``: coupled Brownian paths across dt ladders, Richardson reference):
``fvk paper timestep``, the table of docs/results/studies.md (the study report's own table, mid and top shells)."""

import numpy as np


def table(err_ds) -> str:
    """Markdown: K, integrator, dt, the study's cost, S(0) and Γ^dyn biases at the middle and top shells with their
    errors (paired jackknife over the study's realisations), and the observed orders."""
    from fvk.studies.report import bias_rows, orders_line

    def cell(bias, err):
        return " / ".join(f"{100 * b:+.2f} ± {100 * e:.2f}" for b, e in zip(bias[1:], err[1:])) + " %"

    lines = ["| K | integrator | dt | CPU s / unit time | S(0) bias mid / top | Γ^dyn bias mid / top |",
             "| --- | --- | --- | --- | --- | --- |"]
    for K, name, dt, cost, cells in bias_rows(err_ds):
        lines.append(f"| {K} | {name} | {dt:.2g} | {'diverged' if not np.isfinite(cost) else f'{cost:.3g}'} | "
                     f"{cell(*cells['S0'])} | {cell(*cells['gamma_dyn'])} |")
    g = err_ds.attrs.get("g")
    return "\n".join(lines + ["", (f"g = {float(g):g}. " if g is not None else "") + orders_line(err_ds) + "."])


def run(a) -> int:
    from fvk.io import open_input

    with open_input(a.error, "--error") as ds:
        print(table(ds.load()))
    return 0
