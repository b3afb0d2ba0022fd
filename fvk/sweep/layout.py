"""Where a sweep keeps its files (one source for the Snakemake rules and ``fvk status``)."""

__all__ = ["g_name", "run_paths", "kept_path"]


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
