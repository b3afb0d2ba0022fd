"""On-the-fly estimators of S_n(t) = Re <ξ_n(t0) ξ_{−n}(t0 + t)>, no trajectories kept.

:class:`MultiTau` is a multiple-tau correlator with *decimation*: level 0 sees every
sample (spacing Δ) and holds lags 0..p−1; level k >= 1 sees every 2^k-th sample and
holds lags j·2^k Δ for j = p/2..p−1.  Unlike block-averaging multi-tau correlators it
has no smoothing bias: every lag is an unbiased average over the t0 it saw.  Memory is
O(levels · p · modes) per realisation, independent of run length.

:class:`StaticAccumulator` keeps only Σ |ξ_n|² (lag 0), for ``observables=static``.

Sums are kept per realisation so an MPI reduction can add realisations in a fixed order
(bit-identical results for any number of ranks).  Samples are given as real views of
complex arrays, ``x : float ndarray, shape (R, 2m)`` (re, im interleaved), so that
Re(a conj b) = Σ over each (re, im) pair of a·b.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MultiTau", "StaticAccumulator", "levels_for"]

#: lags per level
DEFAULT_P = 16


def levels_for(max_lag_samples: float, p: int = DEFAULT_P) -> int:
    """Levels so that the largest lag (p−1)·2^{L−1} reaches ``max_lag_samples``."""
    if max_lag_samples <= p - 1:
        return 1
    return 1 + math.ceil(math.log2(max_lag_samples / (p - 1)))


class MultiTau:
    """Decimating multiple-tau correlator for a batch.

    Parameters
    ----------
    R : int          realisations
    m : int          complex values per sample (modes)
    levels : int
    p : int          lags per level (even)
    """

    #: state arrays with a realisation axis (name: axis); the rest is shared
    PER_REALISATION = {"buf": 2, "acc": 2}

    def __init__(self, R: int, m: int, levels: int, p: int = DEFAULT_P):
        if p % 2 or p < 2:
            raise ValueError("p must be even and >= 2")
        self.R, self.m, self.L, self.p = R, m, int(levels), p
        w = 2 * m
        # doubled ring per level: sample s lives at slot s % p and s % p + p, so the
        # newest p samples are a contiguous (reversed) slice
        self.buf = np.zeros((self.L, 2 * p, R, w))
        self.acc = np.zeros((self.L, p, R, w))
        self.count = np.zeros((self.L, p), np.int64)
        self.seen = np.zeros(self.L, np.int64)       # samples received per level
        self.n = 0                                   # samples pushed
        self._tmp = np.empty((p, R, w))

    def lags(self) -> np.ndarray:
        """Lag of each (level, j) in units of the sampling interval, shape (L, p); −1 unused."""
        lag = np.full((self.L, self.p), -1, np.int64)
        lag[0] = np.arange(self.p)
        for k in range(1, self.L):
            j = np.arange(self.p // 2, self.p)
            lag[k, j] = j * 2**k
        return lag

    def push(self, x: np.ndarray) -> None:
        """Add one sample ``x`` (float view, shape (R, 2m))."""
        k = 0
        while k < self.L and self.n % (1 << k) == 0:
            self._push_level(k, x)
            k += 1
        self.n += 1

    def _push_level(self, k: int, x: np.ndarray) -> None:
        p = self.p
        s = int(self.seen[k])
        slot = s % p
        b = self.buf[k]
        b[slot] = x
        b[slot + p] = x
        self.seen[k] = s + 1
        have = min(s + 1, p)                    # lags 0..have−1 available
        j0 = 0 if k == 0 else p // 2
        if have <= j0:
            return
        # newest-first: lag j lives at slot + p − j
        window = b[slot + p - have + 1: slot + p + 1][::-1]      # lags 0..have−1
        t = self._tmp[: have - j0]
        np.multiply(window[j0:have], x, out=t)
        self.acc[k, j0:have] += t
        self.count[k, j0:have] += 1

    def result(self):
        """(lags, sums, counts): lags (Q,) in samples, sums (R, Q, m) of Re products, counts (Q,)."""
        lag = self.lags()
        use = (lag >= 0) & (self.count > 0)
        order = np.argsort(lag[use], kind="stable")
        lags = lag[use][order]
        sums = self.acc[use][order]                                  # (Q, R, 2m)
        sums = sums.reshape(len(lags), self.R, self.m, 2).sum(-1)    # Re(a conj b)
        return lags, np.moveaxis(sums, 1, 0), self.count[use][order]

    # ------------------------------------------------------------------ checkpoints
    def get_state(self) -> dict:
        return {"buf": self.buf, "acc": self.acc, "count": self.count, "seen": self.seen,
                "n": np.int64(self.n)}

    def set_state(self, st: dict) -> None:
        for key in ("buf", "acc", "count", "seen"):
            a = getattr(self, key)
            v = np.asarray(st[key])
            if v.shape != a.shape:
                raise ValueError(f"correlator state {key}: shape {v.shape} != {a.shape}")
            a[...] = v
        self.n = int(st["n"])


class StaticAccumulator:
    """Σ_samples |ξ_n|² per realisation (lag 0 only)."""

    PER_REALISATION = {"acc": 0}

    def __init__(self, R: int, m: int):
        self.R, self.m = R, m
        self.acc = np.zeros((R, 2 * m))
        self.n = 0
        self._tmp = np.empty((R, 2 * m))

    def push(self, x: np.ndarray) -> None:
        np.multiply(x, x, out=self._tmp)
        self.acc += self._tmp
        self.n += 1

    def result(self):
        sums = self.acc.reshape(self.R, self.m, 2).sum(-1)[:, None, :]
        return np.zeros(1, np.int64), sums, np.array([self.n], np.int64)

    def get_state(self) -> dict:
        return {"acc": self.acc, "n": np.int64(self.n)}

    def set_state(self, st: dict) -> None:
        self.acc[...] = np.asarray(st["acc"])
        self.n = int(st["n"])
