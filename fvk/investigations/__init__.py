"""One-off numerical questions (``fvk investigate NAME``; docs: investigations/): each module answers one, from
committed data or from short runs, and prints what its page quotes.  They use only fvk's public functions, and no
product command reads their outputs."""


def kept_run_files(runs: str, g: str, least: int = 3) -> list[str]:
    """The kept run files of one g (``runs``/g{g}/seed*.nc), at least ``least`` of them (else a one-line error)."""
    import glob
    import os

    paths = sorted(glob.glob(os.path.join(runs, f"g{g}", "seed*.nc")))
    if len(paths) < least:
        raise ValueError(f"--runs: {runs}/g{g} holds {len(paths)} run files; need >= {least}")
    return paths
