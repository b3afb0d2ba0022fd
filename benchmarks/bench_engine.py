"""Engine speed at K = 20, R = 8: cubic term, full step, 8 bare FFTs, and a straightforward
numpy implementation, all measured in this process.  Prints medians and ratios.

    python benchmarks/bench_engine.py [--K 20] [--R 8] [--repeat 30]
"""

import argparse
import time

import numpy as np

from fvk import Lattice, RunConfig
from fvk.run.engine import Ensemble
from fvk.numerics.fft import HAVE_FFTW, Plan, empty
from fvk.numerics.nonlinear import CubicTerm


def median_time(fn, repeat, inner=1):
    fn()
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(inner):
            fn()
        ts.append((time.perf_counter() - t) / inner)
    return float(np.median(ts))


class Straightforward:
    """The obvious numpy version: pad to M x M, np.fft.irfft2/rfft2 on full grids."""

    def __init__(self, K, M):
        self.K, self.M = K, M
        qx = np.fft.fftfreq(M, 1 / M)[:, None]
        qy = np.arange(M // 2 + 1)[None, :]
        self.qx, self.qy = qx, qy
        q4 = (qx**2 + qy**2) ** 2
        self.inv = np.where(q4 > 0, 1 / np.where(q4 > 0, q4, 1), 0)

    def pad(self, c):
        K, M = self.K, self.M
        f = np.zeros(c.shape[:-2] + (M, M // 2 + 1), complex)
        f[..., :K + 1, :K + 1] = c[..., :K + 1, :]
        f[..., M - K:, :K + 1] = c[..., K + 1:, :]
        return f

    def __call__(self, xi):
        K, M = self.K, self.M
        f = self.pad(xi)
        qx, qy = self.qx, self.qy
        s = (M, M)
        xx = np.fft.irfft2(-qx**2 * f, s) * M * M
        yy = np.fft.irfft2(-qy**2 * f, s) * M * M
        xy = np.fft.irfft2(-qx * qy * f, s) * M * M
        P = np.fft.rfft2(xx * yy - xy**2) / (M * M)
        chi = P * self.inv
        cxx = np.fft.irfft2(-qx**2 * chi, s) * M * M
        cyy = np.fft.irfft2(-qy**2 * chi, s) * M * M
        cxy = np.fft.irfft2(-qx * qy * chi, s) * M * M
        N = np.fft.rfft2(xx * cyy + yy * cxx - 2 * xy * cxy) / (M * M)
        return np.concatenate([N[..., :K + 1, :K + 1], N[..., M - K:, :K + 1]], axis=-2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--K", type=int, default=20)
    ap.add_argument("--R", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=30)
    a = ap.parse_args()
    K, R = a.K, a.R
    lat = Lattice(K)
    M, Mh = lat.M, lat.M // 2 + 1
    rng = np.random.default_rng(0)
    xi = (rng.standard_normal((R,) + lat.shape) + 1j * rng.standard_normal((R,) + lat.shape)) * lat.mask * 0.01
    lat.hermitian_column(xi)
    out = np.empty_like(xi)
    backend = "fftw" if HAVE_FFTW else "numpy"
    term = CubicTerm(lat, R, backend=backend)

    # 8 bare real FFTs of the same grid and batch: 4 forward + 4 inverse full 2-D transforms
    rr = empty((R, M, M), np.float64, backend)
    cc = empty((R, M, Mh), np.complex128, backend)
    rr[...] = rng.standard_normal(rr.shape)
    fwd = Plan(rr, cc, (1, 2), "r2c", backend)
    cc2 = empty((R, M, Mh), np.complex128, backend)
    rr2 = empty((R, M, M), np.float64, backend)
    inv = Plan(cc2, rr2, (1, 2), "c2r", backend, n=M)

    def bare8():
        for _ in range(4):
            fwd()
            cc2[...] = cc
            inv()

    def bare8_no_copy():
        for _ in range(4):
            fwd()
        cc2[...] = cc
        for _ in range(4):
            inv()

    t_bare = median_time(bare8_no_copy, a.repeat) / R
    t_term = median_time(lambda: term(xi, out), a.repeat) / R
    sf = Straightforward(K, M)
    ref = sf(xi)
    assert np.abs(ref - term(xi, out)).max() < 1e-10 * np.abs(ref).max() + 1e-300
    t_sf = median_time(lambda: sf(xi), max(5, a.repeat // 3)) / R

    # straightforward step: numpy cubic term + exponential Euler + noise drawn per realisation
    gens = [np.random.default_rng(i) for i in range(R)]
    E = np.exp(-0.1 * lat.k2**2 * 1e-6)

    def sf_step():
        z = np.stack([g.standard_normal((2,) + lat.shape) for g in gens])
        n = sf(xi)
        return E * xi - 1e-6 * n + (z[:, 0] + 1j * z[:, 1]) * 1e-3

    t_sf_step = median_time(sf_step, max(5, a.repeat // 3)) / R

    cfg = RunConfig(control_variate="none", K=K, g=0.1, dt=1e-6, t_total=1.0, t_burn=0.0, realisations=R)
    ens = Ensemble(cfg, range(R), backend=backend)
    ens.advance(64)
    steps = 64
    t_step = median_time(lambda: ens.advance(steps), max(3, a.repeat // 5)) / steps / R

    print(f"K = {K}, R = {R}, grid M = {M}, FFT backend = {backend}; medians, microseconds per realisation")
    print(f"  8 bare real 2-D FFTs (M x M)         {t_bare * 1e6:8.1f}")
    print(f"  cubic term, fvk                      {t_term * 1e6:8.1f}   = {t_term / t_bare:.2f} x 8 bare FFTs")
    print(f"  cubic term, straightforward numpy    {t_sf * 1e6:8.1f}   fvk is {t_sf / t_term:.2f} x faster")
    print(f"  full step (eem, dynamic), fvk        {t_step * 1e6:8.1f}   = {t_step / t_term:.2f} x cubic term")
    print(f"  full step, straightforward numpy     {t_sf_step * 1e6:8.1f}   fvk is {t_sf_step / t_step:.2f} x faster")


if __name__ == "__main__":
    main()
