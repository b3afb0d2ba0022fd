"""A sweep over g and seeds: file layout, merge, fits (Γ^dyn, Γ^stat, C), figures.

layout    where a sweep keeps its files (g_name, run_paths, kept_path, sweep_paths)
merge     merge_runs (runs -> S(g, seed, n, t), S_xfit), xfit_modes
fit       fit_sweep (Γ^dyn, Γ^stat, their ratio, C, κ; at dt -> 0), check_dt_bias
analysis  rate fits, control-variate β, jackknife, the paper's C
plots     figures and the text summary
"""

from fvk.sweep.layout import g_name, kept_path, run_paths, sweep_paths

__all__ = ["g_name", "run_paths", "kept_path", "sweep_paths"]
