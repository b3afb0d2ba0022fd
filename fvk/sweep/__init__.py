"""A sweep over g and seeds: file layout, merge, fits (Γ^dyn, Γ^stat, C), figures.

fit       file layout (g_name, run_paths), merge_runs, fit_sweep
analysis  rate fits, control-variate β, jackknife, the paper's C
plots     figures and the text summary
"""
