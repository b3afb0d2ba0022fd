"""Join dt pairs made per g (`fvk study dtpair --g G ...`) into one file along g, for `fvk fit --dt-bias` and
benchmarks/project_paper.py.

    python benchmarks/join_pairs.py PAIR.nc [PAIR.nc ...] --out JOINED.nc

They must share K, dt, integrator, order and levels and have no g twice; the joined file keeps each one's
realisations, seed, run length and start per g (``realisations_by_g`` ... as "g: value" lists).
"""

from __future__ import annotations

import argparse
import sys

import xarray as xr

SAME = ("K", "dt", "integrator", "order", "levels")
PER_G = ("realisations", "seed", "t_total", "t_burn", "init")


def join(paths):
    pairs = [xr.load_dataset(p) for p in paths]
    for p, d in zip(paths[1:], pairs[1:]):
        diff = [k for k in SAME if str(d.attrs.get(k)) != str(pairs[0].attrs.get(k))]
        if diff:
            raise SystemExit(f"join_pairs: {p} differs from {paths[0]} in {', '.join(diff)}")
    gs = [float(g) for d in pairs for g in d.g.values]
    if len(set(gs)) < len(gs):
        raise SystemExit(f"join_pairs: a g appears twice ({gs})")
    out = xr.concat(pairs, "g", combine_attrs="override").sortby("g")
    for k in PER_G:
        out.attrs[f"{k}_by_g"] = ", ".join(f"{float(g):g}: {d.attrs.get(k)}" for d in pairs for g in d.g.values)
    # the smallest count, so that a budget scaling by it never overstates the pairs' size
    out.attrs["realisations"] = min(int(d.attrs["realisations"]) for d in pairs)
    out.attrs["joined_from"] = ", ".join(paths)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("pairs", nargs="+")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    join(a.pairs).to_netcdf(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
