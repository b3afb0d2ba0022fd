"""Theory products: lattice SCE Γ, shell averages, the paper's asymptotic form and a fit of (A, B)."""

from __future__ import annotations

import numpy as np

from fvk.numerics.lattice import Lattice
from fvk.theory import sce

__all__ = ["solution", "table"]


def solution(lat: Lattice, g: float) -> dict:
    """Everything ``fvk theory`` writes, as plain arrays (fvk.io.theory_dataset builds the file).

    Keys: ``gamma`` (2K+1, 2K+1) centred lattice SCE Γ (NaN off the lattice); per shell (S,):
    ``n``, ``gamma_shell``, ``n_modes``, ``gamma_asym_paper``, ``gamma_asym_fit``, ``fit_residual``,
    ``paper_residual``; ``n_axis``, ``gamma_axis``, ``n_diag``, ``gamma_diagonal`` (K,); scalars
    ``iterations``, ``residual``, ``A_paper``, ``B_paper``, ``A_fit``, ``B_fit`` (+ ``_err``),
    ``fit_rms_residual``, ``fit_max_residual``, ``paper_rms_deviation``; and ``lattice``, ``g``.
    """
    res = sce.solve(lat, g)
    n, _, counts = lat.shells()
    gs = lat.shell_average_centred(res.gamma)
    nm = lat.n_max
    A0, B0 = sce.A_series(g), sce.B_series(g)
    fit = sce.fit_asymptotic(n, gs, nm)
    paper = sce.asymptotic(n, nm, A0, B0)
    n_axis, axis, n_diag, diag = sce.directional(res.gamma)
    return {"lattice": lat, "g": float(g), "gamma": res.gamma, "n": n, "gamma_shell": gs, "n_modes": counts,
            "gamma_asym_paper": paper, "gamma_asym_fit": sce.asymptotic(n, nm, fit["A"], fit["B"]),
            "fit_residual": fit["residual"], "paper_residual": paper / gs - 1,
            "n_axis": n_axis, "gamma_axis": axis, "n_diag": n_diag, "gamma_diagonal": diag,
            "iterations": int(res.iterations), "residual": float(res.residual), "A_paper": A0, "B_paper": B0,
            "A_fit": fit["A"], "B_fit": fit["B"], "A_fit_err": fit["A_err"], "B_fit_err": fit["B_err"],
            "fit_rms_residual": fit["rms"], "fit_max_residual": fit["max"],
            "paper_rms_deviation": float(np.sqrt(np.nanmean((paper / gs - 1) ** 2)))}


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
            s = solution(Lattice(K, cutoff, n_max=nm if cutoff == "disk" else None), g)
            rows.append(f"| {cutoff} | {nm:.1f} | {g:g} | {s['A_fit']:.3f} ± {s['A_fit_err']:.3f} | {s['A_paper']:.3f} | "
                        f"{s['B_fit']:.3f} ± {s['B_fit_err']:.3f} | {s['B_paper']:.3f} | "
                        f"{s['fit_rms_residual']:.3f} / {s['fit_max_residual']:.3f} | {s['paper_rms_deviation']:.3f} |")
    return "\n".join(rows)
