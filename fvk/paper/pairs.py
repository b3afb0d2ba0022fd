"""Join dt pairs made per g (`fvk study dtpair --g G ...`) into one file along g, for `fvk fit --dt-bias` and
fvk paper budget; or, with ``--along pair``, start-bias studies of the same g made with other seeds
(`fvk study startbias --seed S ...`) into one with all their pairs.

    fvk paper join --pairs PAIR.nc [PAIR.nc ...] --out JOINED.nc [--along g|pair]

Along g they must share K, dt, integrator, order and levels and have no g twice; the joined file keeps each one's
realisations, seed, run length and start per g (``realisations_by_g`` ... as "g: value" lists).  Along pair they
must share K, dt, integrator, the g, t_max, block, t_eq and start, and no noise stream: a study of seed S and R
rounds draws its pairs' noise from the streams S .. S + R − 1 and its stationary states from S + R
(fvk.studies.startbias.coupled_starts), so seed 12 shares seed 11's second round.  A joined file can be joined
again: it keeps every part's seed and pairs (``seeds_pairs``, "S: N, ...") and the streams they used (``noise_seeds``;
for a joined file made before that attribute, S .. S + N for each part, which covers its rounds).
"""

from __future__ import annotations

import os

import xarray as xr

from fvk.paper import PaperError

SAME = ("K", "dt", "integrator", "order", "levels")
PER_G = ("realisations", "seed", "t_total", "t_burn", "init", "init_scale")


def join(paths):
    pairs = [xr.load_dataset(p) for p in paths]
    for p, d in zip(paths[1:], pairs[1:]):
        diff = [k for k in SAME if str(d.attrs.get(k)) != str(pairs[0].attrs.get(k))]
        if diff:
            raise PaperError(f"{p} differs from {paths[0]} in {', '.join(diff)}")
    gs = [float(g) for d in pairs for g in d.g.values]
    if len(set(gs)) < len(gs):
        raise PaperError(f"a g appears twice ({gs})")
    out = xr.concat(pairs, "g", combine_attrs="override").sortby("g")
    for k in PER_G:
        out.attrs[f"{k}_by_g"] = ", ".join(f"{float(g):g}: {d.attrs.get(k)}" for d in pairs for g in d.g.values)
    # the smallest count, so that a budget scaling by it never overstates the pairs' size
    out.attrs["realisations"] = min(int(d.attrs["realisations"]) for d in pairs)
    out.attrs["joined_from"] = ", ".join(paths)
    return out


SAME_PAIRS = ("K", "dt", "integrator", "t_max", "block", "t_eq", "init", "init_scale", "init_scale_by_g", "shells")


def seed_parts(d):
    """[(seed, pairs)] of a start-bias study: a joined file's seeds_pairs "S: N, ...", else its own seed."""
    parts = [tuple(int(x) for x in item.split(":")) for item in str(d.attrs.get("seeds_pairs", "")).split(",")
             if ":" in item]
    return parts or [(int(d.attrs["seed"]), d.sizes["pair"])]


def noise_seeds(d):
    """The noise streams a start-bias study used (see the module's docstring)."""
    if "noise_seeds" in d.attrs:
        return {int(x) for x in str(d.attrs["noise_seeds"]).split(",")}
    if "seeds_pairs" in d.attrs:                  # joined before noise_seeds: N pairs came from at most N rounds
        return {s + i for s, n in seed_parts(d) for i in range(n + 1)}
    seed = int(d.attrs["seed"])
    return set(range(seed, seed + int(d.attrs["rounds"]) + 1))


def join_pairs(paths):
    """Start-bias studies of one set of g, other noise, along their pairs."""
    runs = [xr.load_dataset(p) for p in paths]
    for p, d in zip(paths[1:], runs[1:]):
        diff = [k for k in SAME_PAIRS if str(d.attrs.get(k)) != str(runs[0].attrs.get(k))]
        if diff or list(d.g.values) != list(runs[0].g.values):
            raise PaperError(f"{p} differs from {paths[0]} in {', '.join(diff) or 'g'}")
    streams = [noise_seeds(d) for d in runs]
    for i in range(len(runs)):
        for j in range(i):
            common = streams[i] & streams[j]
            if common:
                raise PaperError(f"{paths[j]} and {paths[i]} use the same noise streams (seeds "
                                 f"{', '.join(str(x) for x in sorted(common))}): the pairs would share their noise")
    out = xr.concat(runs, "pair", data_vars="minimal", coords="minimal", compat="override",
                    combine_attrs="override")
    out = out.assign_coords(pair=range(out.sizes["pair"]))
    out.attrs["seeds_pairs"] = ", ".join(f"{s}: {n}" for d in runs for s, n in seed_parts(d))
    out.attrs["noise_seeds"] = ", ".join(str(x) for x in sorted(set().union(*streams)))
    out.attrs["joined_from"] = ", ".join(paths)
    return out


def run(a) -> int:
    from fvk.io import check_distinct, check_target, encoding, write_dataset

    pairs = a.pairs
    check_target(a.out, "--out")
    check_distinct({"--out": a.out, **{f"--pairs ({p})": p for p in pairs}})
    for p in pairs:
        if not os.path.isfile(p):
            raise PaperError(f"no such file: {p}")
    out = (join if a.along == "g" else join_pairs)(pairs)
    write_dataset(out, a.out, encoding(out))
    print(f"fvk paper join: {len(pairs)} files joined along {a.along} into {a.out}")
    return 0
