"""Independent reference implementations (dense sums), used only by the tests."""

import numpy as np


def lattice_modes(K, cutoff="square", n_max=None):
    r = np.arange(-K, K + 1)
    nx, ny = np.meshgrid(r, r, indexing="ij")
    keep = np.ones_like(nx, bool)
    if cutoff == "disk":
        n_max = K if n_max is None else n_max
        keep = nx**2 + ny**2 <= n_max**2 * (1 + 1e-12)
    return nx[keep], ny[keep]


def cross(ax, ay, bx, by):
    return ax * by - ay * bx


def triple_sum(xi, cutoff="square", n_max=None):
    """N_n = ½ Σ_{l1≠n} Σ_{l2} Σ_{l3} V ξ_l1 ξ_l2 ξ_l3, V = δ |n×l1|²|l2×l3|²/|n−l1|^4,
    every l in the lattice; centred layout in and out."""
    K = (xi.shape[0] - 1) // 2
    mx, my = lattice_modes(K, cutoff, n_max)
    inlat = np.zeros(xi.shape, bool)
    inlat[mx + K, my + K] = True
    inlat[K, K] = True  # ξ_0 = 0 anyway
    out = np.zeros_like(xi)
    for nx, ny in zip(mx, my):
        # l1, l2 over the lattice; l3 = n − l1 − l2 must lie in it
        l1x, l2x = np.meshgrid(mx, mx, indexing="ij")
        l1y, l2y = np.meshgrid(my, my, indexing="ij")
        l3x, l3y = nx - l1x - l2x, ny - l1y - l2y
        ok = (np.abs(l3x) <= K) & (np.abs(l3y) <= K)
        ok[ok] = inlat[l3x[ok] + K, l3y[ok] + K]
        ok &= ~((l1x == nx) & (l1y == ny))
        l1x, l1y, l2x, l2y, l3x, l3y = (a[ok] for a in (l1x, l1y, l2x, l2y, l3x, l3y))
        dx, dy = nx - l1x, ny - l1y
        V = cross(nx, ny, l1x, l1y) ** 2 * cross(l2x, l2y, l3x, l3y) ** 2 / (dx**2 + dy**2) ** 2
        out[nx + K, ny + K] = 0.5 * np.sum(V * xi[l1x + K, l1y + K] * xi[l2x + K, l2y + K] * xi[l3x + K, l3y + K])
    return out


def random_hermitian(K, rng, cutoff="square", n_max=None, scale=1.0):
    """A random Hermitian field (centred layout) with ξ_0 = 0, zero off the cutoff."""
    a = rng.standard_normal((2 * K + 1, 2 * K + 1)) + 1j * rng.standard_normal((2 * K + 1, 2 * K + 1))
    a = 0.5 * (a + np.conj(a[::-1, ::-1])) * scale
    a[K, K] = 0
    mx, my = lattice_modes(K, cutoff, n_max)
    keep = np.zeros(a.shape, bool)
    keep[mx + K, my + K] = True
    return np.where(keep, a, 0)


def sce_rhs_dense(gamma, K, g, cutoff="square", n_max=None):
    """g|n|^4 + ½ Σ_{l≠n} |l|² |n×l|^4 / (Γ_l |n−l|^4), O(N²) over the lattice (dict by mode)."""
    mx, my = lattice_modes(K, cutoff, n_max)
    nz = (mx != 0) | (my != 0)
    mx, my = mx[nz], my[nz]
    G = gamma[mx + K, my + K]
    out = np.full(gamma.shape, np.nan)
    for nx, ny in zip(mx, my):
        d2 = (nx - mx) ** 2 + (ny - my) ** 2
        ok = d2 > 0
        term = (mx**2 + my**2) * cross(nx, ny, mx, my) ** 4 / (G * np.where(ok, d2, 1) ** 2)
        out[nx + K, ny + K] = g * (nx**2 + ny**2) ** 2 + 0.5 * np.sum(term[ok])
    return out


def ou_zscores(ds, g, dt, realisations, it):
    """z = (S − S_exact)/σ at lag index ``it`` for one mode of each ±n pair, exact OU reference.

    S_exact = e^{−λt}/(2 g n²) with λ = g n^4.  For a complex OU mode the product
    Re ξ(t0) ξ*(t0+t) has variance S(0)²(1+c²)/2 (c = e^{−λt}); samples dt apart are
    correlated with ρ ≈ e^{−2λ dt}, so an average over N samples and R realisations has
    σ = S(0) sqrt((1+c²)/2 · (1+ρ)/((1−ρ) N R)).
    """
    nx, ny = np.meshgrid(ds.nx.values, ds.ny.values, indexing="ij")
    one = (ny > 0) | ((ny == 0) & (nx > 0))
    k2 = (nx**2 + ny**2)[one].astype(float)
    lam = g * k2**2
    S0 = 1 / (2 * g * k2)
    rho = np.exp(-2 * lam * dt)
    c = np.exp(-lam * float(ds.t[it]))
    sig = S0 * np.sqrt((1 + c**2) / 2 * (1 + rho) / (1 - rho) / (int(ds.n_samples[it]) * realisations))
    return (ds.S_mode.values[:, :, it][one] - S0 * c) / sig


#: a K = 3, g = 0.1 etd2 run from the SCE start with the control variates, a fraction of a second
SMALL_CV_RUN = ["--K", "3", "--g", "0.1", "--dt", "1e-3", "--t-total", "0.3", "--t-burn", "0.05", "--realisations",
                "1", "--integrator", "etd2", "--init", "sce", "--control-variate", "sce", "--quiet", "--no-checkpoint"]


def simulate_seeds(fvk, folder, seeds=3, options=SMALL_CV_RUN):
    """``fvk simulate`` of ``options`` for seeds 0..seeds-1 into folder/r{seed}.nc (each must succeed): the paths."""
    import subprocess

    runs = [str(folder / f"r{s}.nc") for s in range(seeds)]
    for s, out in enumerate(runs):
        r = subprocess.run(fvk + ["simulate", *options, "--seed", str(s), "--out", out], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    return runs
