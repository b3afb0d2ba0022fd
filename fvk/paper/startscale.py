"""The start's variance scale per g (RunConfig init_scale, a sweep's init_scale_by_g) from a sweep's fits: the
measured S over the SCE's, Γ_SCE/Γ^stat, averaged over the slowest shells (the ones a start below the stationary
law keeps longest: they relax at 2Γ).

    fvk paper start-scale [--fits results/paper/gamma.nc] [--shells 3]

Prints per g the ratio at each of the slowest ``--shells`` shells with its error (the fits' seed-to-seed error of
Γ^stat) and their mean, rounded to 3 digits, as the config line to paste (init_scale_by_g).
"""

import numpy as np

def scales(fits, shells=3):
    """{g: (ratios (shells,), their errors, the mean)}: Γ_SCE/Γ^stat = S/S_SCE at the slowest shells."""
    out = {}
    for g in fits.g.values:
        f = fits.sel(g=g).isel(n=slice(0, shells))
        r = f.gamma_sce.values / f.gamma_stat.values
        e = r * f.gamma_stat_err.values / f.gamma_stat.values
        out[float(g)] = (r, e, float(np.mean(r)))
    return out


def run(a) -> int:
    from fvk.io import open_input
    from fvk.paper import FITS

    with open_input(a.fits, "--fits", FITS) as fits:
        n = fits.n.values[:a.shells]
        print(f"{a.fits} ({int(fits.attrs.get('seeds', 0))} seeds): S/S_SCE = Γ_SCE/Γstat at |n| = "
              + ", ".join(f"{x:.3g}" for x in n))
        res = scales(fits, a.shells)
    for g, (r, e, m) in res.items():
        print(f"  g = {g:g}: " + ", ".join(f"{x:.3f} ± {y:.3f}" for x, y in zip(r, e)) + f"; mean {m:.3f}")
    print("init_scale_by_g: {" + ", ".join(f"{g:g}: {m:.3g}" for g, (_, _, m) in res.items()) + "}")
    return 0
