"""Theory datasets: lattice SCE Γ, shell averages, the paper's asymptotic form and a fit."""

from __future__ import annotations

import numpy as np

from fvk.theory import sce
from fvk.io import encoding, provenance

__all__ = ["theory_dataset"]


def theory_dataset(K: int, g: float, cutoff: str = "square", n_max: float | None = None):
    """(dataset, encoding) for ``fvk theory``: gamma(nx, ny), gamma_shell(n), the asymptotic
    curve with the paper's A(g), B(g), and (A, B) fitted to the shell averages."""
    import xarray as xr

    gamma = sce.solve(K, g, cutoff, n_max)
    nm = float(gamma.attrs["n_max"])
    n, gs, counts = sce.shell_average(gamma.values, K)
    A0, B0 = sce.A_series(g), sce.B_series(g)
    fit = sce.fit_asymptotic(n, gs, nm)
    axis, diag = sce.directional(gamma)
    ds = xr.Dataset(
        {
            "gamma": gamma,
            "gamma_shell": (("n",), gs, {"long_name": "shell average of the lattice SCE Gamma", "units": "1"}),
            "n_modes": (("n",), counts, {"long_name": "lattice modes in the shell", "units": "1"}),
            "gamma_asym_paper": (("n",), sce.asymptotic(n, nm, A0, B0),
                                 {"long_name": "asymptotic Gamma with the paper's A(g), B(g)", "units": "1"}),
            "gamma_asym_fit": (("n",), sce.asymptotic(n, nm, fit["A"], fit["B"]),
                               {"long_name": "asymptotic Gamma with (A, B) fitted to gamma_shell", "units": "1"}),
            "fit_residual": (("n",), fit["residual"],
                             {"long_name": "relative residual gamma_asym_fit/gamma_shell - 1", "units": "1"}),
            "paper_residual": (("n",), sce.asymptotic(n, nm, A0, B0) / gs - 1,
                               {"long_name": "relative deviation gamma_asym_paper/gamma_shell - 1", "units": "1"}),
            "gamma_axis": axis.assign_attrs(long_name="Gamma along the lattice axis (n, 0)", units="1"),
            "gamma_diagonal": diag.assign_attrs(long_name="Gamma along the diagonal (n, n)", units="1"),
        },
        coords={"n": ("n", n, {"long_name": "wavevector magnitude |n|", "units": "1"})},
    )
    ds["nx"].attrs.update(long_name="wavevector component n_x", units="1")
    ds["ny"].attrs.update(long_name="wavevector component n_y", units="1")
    ds.attrs.update(provenance())
    ds.attrs.update({"title": "fvk theory: lattice SCE solution", "K": K, "g": float(g), "cutoff": cutoff,
                     "n_max": nm, "iterations": int(gamma.attrs["iterations"]),
                     "residual": float(gamma.attrs["residual"]),
                     "A_paper": A0, "B_paper": B0, "A_fit": fit["A"], "B_fit": fit["B"],
                     "A_fit_err": fit["A_err"], "B_fit_err": fit["B_err"],
                     "fit_rms_residual": fit["rms"], "fit_max_residual": fit["max"],
                     "paper_rms_deviation": float(np.sqrt(np.nanmean((sce.asymptotic(n, nm, A0, B0) / gs - 1) ** 2)))})
    gamma_attrs = dict(ds["gamma"].attrs)
    ds["gamma"].attrs = {k: v for k, v in gamma_attrs.items() if k in ("long_name", "units")}
    enc = encoding(ds)
    return ds, enc


def table(g_values=(0.0, 0.01, 0.1, 1.0), n_maxes=(20.0, 20 * 2**0.5), square_K=(20,)) -> str:
    """Markdown table: (A, B) fitted to the lattice solution beside the paper's series, for disk
    cutoffs of radius n_max and for the square lattice |nx|, |ny| <= K (the paper's, n_max = K√2)."""
    import math

    rows = ["| cutoff | n_max | g | A fit | A paper | B fit | B paper | fit rms / max residual | "
            "paper-formula rms deviation |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    cases = [("disk", nm, int(math.ceil(nm - 1e-9))) for nm in n_maxes] + \
            [("square", K * math.sqrt(2), K) for K in square_K]
    for cutoff, nm, K in cases:
        for g in g_values:
            gamma = sce.solve(K, g, cutoff, n_max=nm if cutoff == "disk" else None)
            n, gs, _ = sce.shell_average(gamma.values, K)
            fit = sce.fit_asymptotic(n, gs, nm)
            dev = sce.asymptotic(n, nm, sce.A_series(g), sce.B_series(g)) / gs - 1
            rows.append(f"| {cutoff} | {nm:.1f} | {g:g} | {fit['A']:.3f} ± {fit['A_err']:.3f} | {sce.A_series(g):.3f} | "
                        f"{fit['B']:.3f} ± {fit['B_err']:.3f} | {sce.B_series(g):.3f} | "
                        f"{fit['rms']:.3f} / {fit['max']:.3f} | {np.sqrt(np.nanmean(dev ** 2)):.3f} |")
    return "\n".join(rows)
