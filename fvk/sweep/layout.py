"""Where a sweep keeps its files (one source for the Snakemake rules and ``fvk status``)."""

__all__ = ["g_name", "run_paths", "kept_path", "sweep_paths", "readable_run"]


#: the kind of a sweep's fits file: its title is "fvk <kind>" (fvk.sweep.fit), which fvk.io.open_input checks
FITS_KIND = "sweep: decay-rate fits"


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


def readable_run(path: str) -> bool:
    """Whether ``path`` is a run file (full or slim) that can be read: NetCDF, an fvk run's title and its estimate
    (``S``, or in a slim file of format 2, which re-makes S, the kept ``S_plain_mode``).  False for a truncated or
    foreign file (the sweep refuses those; ``fvk status --repair`` moves them aside)."""
    try:
        import netCDF4

        with netCDF4.Dataset(path) as nc:
            estimate = "S" in nc.variables or (int(getattr(nc, "slim", 0)) >= 2 and "S_plain_mode" in nc.variables)
            return estimate and str(getattr(nc, "title", "")).startswith("fvk run")
    except Exception:  # noqa: BLE001 - truncated, not NetCDF, unreadable
        return False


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


def init_scales(value, gs) -> dict:
    """The sweep key ``init_scale_by_g`` resolved for the sweep's g: {g_name(g): scale}.

    ``value``: a mapping g -> scale (YAML), or its command-line form "0:1.44,0.1:1.38" (``--config``); every g of
    the sweep must have a finite scale > 0 (g it names beyond the sweep's are not used: a sweep narrowed by
    ``--config g_values=...`` keeps its map).  Raises ValueError with a one-line reason."""
    if isinstance(value, str):
        pairs = {}
        for item in filter(None, (x.strip() for x in value.split(","))):
            key, sep, v = item.partition(":")
            if not sep:
                raise ValueError(f"config init_scale_by_g: {item!r} is not G:SCALE (e.g. '0:1.44,0.1:1.38')")
            pairs[key.strip()] = v.strip()
        value = pairs
    if not isinstance(value, dict) or not value:
        raise ValueError(f"config init_scale_by_g: a mapping g -> scale (or 'G:SCALE,...'), got {value!r}")
    out = {}
    for key, v in value.items():
        try:
            g, s = float(key), float(v)
        except (TypeError, ValueError):
            raise ValueError(f"config init_scale_by_g: {key!r}: {v!r} is not a number") from None
        if not (s > 0 and s < float("inf")):
            raise ValueError(f"config init_scale_by_g: the scale of g = {key} must be a finite number > 0, got {v!r}")
        out[g_name(g)] = s
    names = [g_name(g) for g in gs]
    missing = [g for g in names if g not in out]
    if missing:
        raise ValueError(f"config init_scale_by_g: no scale for g = {', '.join(missing)}")
    return {g: out[g] for g in names}


def _integer(v, what):
    """``v`` as an exact integer (an int, or a string of one), else ValueError naming ``what``."""
    from fvk.run.config import integer_string

    if isinstance(v, bool) or not isinstance(v, (int, str)):
        raise ValueError(f"{what}: not an integer: {v!r}")
    if isinstance(v, str):
        iv = integer_string(v)
        if iv is None or not v.strip().lstrip("+-").isdigit():
            raise ValueError(f"{what}: not an integer: {v!r}")
        return iv
    return v


def sweep_seeds(seeds) -> list[int]:
    """A sweep's seeds from its config: a count N (seeds 0..N-1) or a list of seeds, each an exact integer; a float
    such as 3.0, a word or a negative value is refused (one line)."""
    if isinstance(seeds, list):
        out = [_integer(s, "config seeds") for s in seeds]
        if any(s < 0 for s in out):
            raise ValueError(f"config seeds: seeds must be >= 0, got {seeds}")
        return out
    n = _integer(seeds, "config seeds (a count or a list of seeds)")
    if n < 0:
        raise ValueError(f"config seeds: a count must be >= 0, got {n}")
    return list(range(n))


def sweep_g(values) -> list[float]:
    """A sweep's g values: a number or a list of numbers (numeric strings read as numbers), each >= 0."""
    import math

    values = values if isinstance(values, list) else [values]
    try:
        out = [float(g) for g in values if not isinstance(g, bool)]
    except (TypeError, ValueError):
        raise ValueError(f"config g: not a list of numbers: {values}") from None
    if len(out) != len(values) or any(not (math.isfinite(g) and g >= 0) for g in out):
        raise ValueError(f"config g: values must be numbers >= 0, got {values}")
    return out
