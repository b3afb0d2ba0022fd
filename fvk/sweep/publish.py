"""``fvk publish``: a finished sweep's compact outputs for committing (fits, shell-averaged S of the estimate the fits
use, figures, summary, a README with the run options and wall times), every file under 5 MB at K = 20 with
10 seeds x 4 g.  Every path is checked before anything is written."""

from __future__ import annotations

import os

import numpy as np

from fvk.estimators import merged_fields
from fvk.io import PathError, check_target

#: the kind (title) of a published shells file: fvk fit and fvk plot refuse it as a merged file
PUBLISHED_TITLE = "fvk published: merged shells of one estimate (fvk merge re-makes the others from the runs)"
FILES = ("S.nc", "gamma.nc", "README.md", "S_xfit_loo.nc")
#: the jackknife replicas of the headline estimate, published beside it: every published error re-made from them
LOO = "S_xfit_loo"


def _inside(a: str, b: str) -> bool:
    """Whether path ``a`` is ``b`` or lies inside it (both resolved)."""
    a, b = os.path.realpath(a), os.path.realpath(b)
    return a == b or os.path.commonpath([a, b]) == b


def check_publish(results: str, out: str, paths: dict) -> list[str]:
    """Refuse an ``out`` that is, holds or lies inside ``results`` (publishing would replace its inputs), a file
    where a folder is wanted, a results folder without figures, or an output that cannot be written; returns the
    figures to copy.  Nothing is written."""
    if _inside(out, results) or _inside(results, out):
        raise PathError(f"--out: {out} and --results {results} overlap: publishing would replace the sweep's own "
                        "files; give a folder outside it")
    if os.path.exists(out) and not os.path.isdir(out):
        raise PathError(f"--out: {out} exists and is not a folder")
    figs = paths["figures"]
    if not os.path.isdir(figs):
        raise PathError(f"--results: {results} has no figures folder {figs} (the sweep's plots rule makes it)")
    names = sorted(n for n in os.listdir(figs) if n.endswith(".png"))
    for name in FILES:
        check_target(os.path.join(out, name), "--out")
    for name in names:
        check_target(os.path.join(out, "figures", name), "--out")
    return names


def published_shells(merged, head: str):
    """(dataset, encoding, dropped): the merged shells without per-mode fields, per seed only the estimate ``head``
    the fits use (float32), S_shadow_exact once where it is the same for every seed (it is exact)."""
    from fvk.io import encoding

    shells = merged.drop_vars([v for v in merged.data_vars if "nx" in merged[v].dims or "ny" in merged[v].dims])
    shells = shells.drop_dims([d for d in ("nx", "ny") if d in shells.dims])
    if "S_shadow_exact" in shells:
        X = shells["S_shadow_exact"]
        if all(np.array_equal(X.isel(seed=0).values, X.isel(seed=i).values, equal_nan=True)
               for i in range(X.sizes["seed"])):
            shells["S_shadow_exact"] = X.isel(seed=0, drop=True)
    estimates = ("S", "S_xfit", "S_xfit_loo") + merged_fields()
    # per seed only the estimate the fits use (float32 at 10 seeds x 4 g at K = 20: 3.8 MB); the other
    # per-seed shells are re-made from the run files by fvk merge
    dropped = [v for v in estimates if v != head and v in shells and "seed" in shells[v].dims and "t" in shells[v].dims]
    shells = shells.drop_vars(dropped)
    shells.attrs["dropped_by_publish"] = ", ".join(dropped)
    shells.attrs["title"] = PUBLISHED_TITLE
    enc = encoding(shells, 6)
    for v in estimates:                            # float32: 6e-8 relative, far below the
        if v in shells:                            # statistical errors; keeps the file small
            enc[v] = {**enc.get(v, {}), "dtype": "float32"}
    return shells, enc, dropped


def published_replicas(merged, head: str):
    """(dataset, encoding) of S_xfit_loo.nc: the jackknife replicas of the seed mean of ``head`` (float32) from which
    fvk fit's errors of the S_xfit rates are made (fvk.sweep.analysis.fit_decay with ``loo``); None where the fits
    used another estimate or the sweep had fewer than 3 seeds."""
    from fvk.io import encoding

    if head != "S_xfit" or LOO not in merged:
        return None
    rep = merged[[LOO]].drop_dims([d for d in ("nx", "ny") if d in merged.dims], errors="ignore")
    rep.attrs = {k: v for k, v in merged.attrs.items() if k in ("K", "n_max", "cutoff", "integrator", "dt", "g")}
    rep.attrs["title"] = PUBLISHED_TITLE
    enc = encoding(rep, 6)
    enc[LOO] = {**enc.get(LOO, {}), "dtype": "float32"}
    return rep, enc


def published_inputs(folder: str) -> tuple[str, str]:
    """The files of a published folder that re-make its fits: S.nc and the replicas (S_xfit_loo.nc)."""
    return os.path.join(folder, "S.nc"), os.path.join(folder, f"{LOO}.nc")


def open_published(folder: str, option: str = "--published"):
    """A published folder's S.nc with its jackknife replicas (S_xfit_loo.nc, where published) joined in: what
    :func:`fvk.sweep.fit.fit_sweep` needs to re-make the folder's headline fits and their errors without the runs
    (the other per-seed estimates are not published, so neither are their fits).  One-line errors."""
    from fvk.io import open_input

    if not os.path.isdir(folder):
        raise PathError(f"{option}: {folder} is not a folder (give a published folder, e.g. results/paper)")
    shells_path, loo = published_inputs(folder)
    with open_input(shells_path, option) as s:
        if s.attrs.get("title") != PUBLISHED_TITLE:
            raise PathError(f"{option}: {folder}/S.nc is not a published file (title {s.attrs.get('title', 'none')!r}; "
                            "a sweep's own merged file is given with --merged)")
        shells = s.load()
    if "S_xfit" in shells and os.path.exists(loo):
        with open_input(loo, option) as r:
            shells[LOO] = r[LOO].load()
    return shells


def readme(merged, head: str, shells, dropped: list, summary: str, fits_path: str = "gamma.nc") -> str:
    """The published folder's README: the run options, the wall times, what each file holds, the summary (between
    markers, so that ``fvk paper embed`` re-makes it from ``fits_path`` when the summary's wording changes)."""
    wall = merged["wall_time_s"].values
    a = merged.attrs
    others = ("the other per-seed shells (" + ", ".join(d for d in dropped if d != LOO)
              + ") are re-made from the run files by fvk merge" if dropped else "no other per-seed shells")
    loo = (f", S_xfit_loo.nc (the jackknife replicas {LOO}(g, seed, n, t) of the seed mean of S_xfit, float32: "
           "fvk fit's errors of the S_xfit rates are their jackknife)" if head == "S_xfit" and LOO in merged else "")
    return (f"# fvk sweep outputs: K = {a.get('K')}, {len(merged.g)} g x {len(merged.seed)} seeds\n\n"
            f"integrator {a.get('integrator')}, dt = {a.get('dt')}, t_total = {a.get('t_total')}, "
            f"t_burn = {a.get('t_burn')}, init {a.get('init')}, control variate {a.get('control_variate')}, "
            f"precision {a.get('precision')}, fft_planning {a.get('fft_planning')}\n\n"
            f"stepping wall time per run: median {np.median(wall):.0f} s, total {wall.sum() / 3600:.2f} h "
            f"(one core each)\n\nFiles: S.nc (the merged shells in float32: {head}(g, seed, n, t), the estimate the fits "
            f"use{'; S_shadow_exact once' if 'S_shadow_exact' in shells else ''}; {others}), "
            f"gamma.nc (fits){loo}, figures/, summary below.\n\n<!-- fvk paper summary --fits {fits_path} -->\n"
            f"```\n{summary.strip()}\n```\n<!-- end -->\n")
