"""Where a sweep keeps its files (one source for the Snakemake rules and ``fvk status``)."""

__all__ = ["g_name", "run_paths", "kept_path", "sweep_paths"]


def g_name(g) -> str:
    """A g value as it appears in file names: 0, 0.01, 0.1, 1."""
    g = float(g)
    return str(int(g)) if g.is_integer() else repr(g)


def run_paths(results: str, g: str, seed) -> dict:
    """Where a sweep keeps the run (g as in file names, or a wildcard "{g}"): run file, checkpoint, log."""
    return {"run": f"{results}/runs/g{g}/seed{seed}.nc",
            "checkpoint": f"{results}/checkpoints/g{g}_seed{seed}.h5",
            "log": f"{results}/logs/simulate/g{g}_seed{seed}.log"}


def kept_path(keep: str, g: str, seed) -> str:
    """Where a sweep with ``keep_runs: KEEP`` keeps a run as a slim run file (fvk slim)."""
    return f"{keep}/g{g}/seed{seed}.nc"


def sweep_paths(results: str) -> dict:
    """Where a sweep keeps what it makes from the runs: merged file, theory per g ("{g}" a wildcard, or
    format it), fits, figures folder, summary, wisdom, and the logs of those steps."""
    return {"merged": f"{results}/merged/S.nc",
            "theory": f"{results}/theory/g{{g}}.nc",
            "fits": f"{results}/fits/gamma.nc",
            "figures": f"{results}/figures",
            "summary": f"{results}/summary.txt",
            "wisdom": f"{results}/fftw_wisdom.npz",
            "log_merge": f"{results}/logs/merge.log",
            "log_theory": f"{results}/logs/theory/g{{g}}.log",
            "log_fit": f"{results}/logs/fit.log",
            "log_plots": f"{results}/logs/plots.log",
            "log_slim": f"{results}/logs/slim/g{{g}}_seed{{seed}}.log"}
