"""The two dt_extrapolation runs (seeds 0, 1) combined and applied to the production ratio (dt_extrapolation.md).

    python docs/investigations/dt_extrapolation_combine.py      (a second)
"""
import math, numpy as np, xarray as xr
a, b = xr.load_dataset("docs/investigations/dt_extrapolation_seed0.nc").sel(g=0.0), xr.load_dataset("docs/investigations/dt_extrapolation_seed1.nc").sel(g=0.0)
n = a.n.values
w = n <= 20 * math.sqrt(2) / 4 * (1 + 1e-12)
# the two halves: independent realisations (seeds 0 and 1, 5 each); per shell the mean of the two biases,
# its error from their two jackknife errors
bias = 0.5 * (a.bias.values + b.bias.values)
err = 0.5 * np.hypot(a.bias_err.values, b.bias_err.values)
prod = xr.load_dataset("results/paper/gamma.nc").sel(g=0.0)
r0 = prod.ratio_stat_dyn.reindex(n=n, method="nearest", tolerance=1e-9).values
e0 = np.hypot(prod.ratio_stat_dyn_err, prod.ratio_stat_dyn_syst).reindex(n=n, method="nearest", tolerance=1e-9).values
ext, ee = r0 - bias, np.hypot(e0, err)
print("  n     bias at dt = 2.25e-6 (A | B | mean)              production ratio -> dt -> 0")
for k in np.flatnonzero(w):
    print(f"  {n[k]:5.2f}  {a.bias.values[k]:+.5f}±{a.bias_err.values[k]:.5f} | {b.bias.values[k]:+.5f}±{b.bias_err.values[k]:.5f}"
          f" | {bias[k]:+.5f}±{err[k]:.5f}    {r0[k]:.4f} -> {ext[k]:.4f} ± {ee[k]:.4f}")
wt = 1 / err[w] ** 2
mb, mbe = float(np.sum(wt * bias[w]) / wt.sum()), 1 / math.sqrt(wt.sum())
ww = 1 / ee[w] ** 2
m, me = float(np.sum(ww * ext[w]) / ww.sum()), 1 / math.sqrt(ww.sum())
print(f"window mean bias {mb:+.5f} ± {mbe:.5f}; production window mean {float(prod.qlin_ratio):.4f} ± "
      f"{math.hypot(float(prod.qlin_ratio_err), float(prod.qlin_ratio_syst)):.4f}; at dt -> 0: {m:.4f} ± {me:.4f} "
      f"({(m - 1) / me:+.1f} sigma from 1)")
print(f"shells with |bias| > 2 err: {int(np.sum(np.abs(bias[w]) > 2 * err[w]))} of {int(w.sum())}")
