"""On-the-fly estimators of S_n(t) = Re <ξ_n(t0) ξ_{−n}(t0 + t)>, no trajectories kept.

:class:`MultiTau` is a multiple-tau correlator with *decimation*: level 0 sees every
sample (spacing Δ) and holds lags 0..p−1; level k >= 1 sees every 2^k-th sample and
holds lags j·2^k Δ for j = p/2..p−1.  Unlike block-averaging multi-tau correlators it
has no smoothing bias: every lag is an unbiased average over the t0 it saw.  Memory is
O(levels · p · modes) per realisation, independent of run length.

:class:`StaticAccumulator` keeps only Σ |ξ_n|² (lag 0), for ``observables=static``.

:class:`Poisson` is the internal (Poisson-equation) control variate of S_n(0) (docs/methods/model.md §13).

Sums are kept per realisation so an MPI reduction can add realisations in a fixed order
(bit-identical results for any number of ranks).  Samples are given as real views of
complex arrays, ``x : float ndarray, shape (R, 2m)`` (re, im interleaved), so that
Re(a conj b) = Σ over each (re, im) pair of a·b.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MultiTau", "StaticAccumulator", "Poisson", "internal_estimate", "levels_for"]

#: lags per level
DEFAULT_P = 16


def levels_for(max_lag_samples: float, p: int = DEFAULT_P) -> int:
    """Levels so that the largest lag (p−1)·2^{L−1} reaches ``max_lag_samples``."""
    if max_lag_samples <= p - 1:
        return 1
    return 1 + math.ceil(math.log2(max_lag_samples / (p - 1)))


class MultiTau:
    """Decimating multiple-tau correlator for a batch, evaluated in blocks.

    Level k keeps the last p samples it saw plus a block of up to B_k = max(1, B >> k)
    new ones; when the block is full, every lag's products over the block are summed at
    once (``einsum``, columns in cache-sized chunks) — the same products as a
    sample-by-sample update at a fraction of the memory traffic.

    Parameters
    ----------
    R : int          realisations
    m : int          complex values per sample (modes)
    levels : int
    p : int          lags per level (even)
    block : int      level-0 block length B
    dtype            of the history and of each block's products and sums (float64, or float32 for a
                     single-precision state: the history holds the state's own values, and the block sums of
                     at most B products each are added to the float64 totals)
    """

    #: columns per einsum call (fits the level-0 block in L2 cache)
    CHUNK = 2048

    def __init__(self, R: int, m: int, levels: int, p: int = DEFAULT_P, block: int = 64, cross=None, auto=None,
                 own=0, dtype=np.float64):
        """``cross`` = (later, earlier): two equal-length ranges of the m complex values; the
        correlator then also sums Re(x_earlier(t0) conj x_later(t0 + t)) per lag, returned after
        the auto-correlations (the Poisson lag control, docs/methods/model.md §13).  ``auto``: the auto-correlations
        of the first ``auto`` complex values only (default all m; the others are kept for ``cross``).
        ``own``: for every lag also the *zero* lag over that lag's own t0 — Σ |x(t0)|² of the first ``own``
        complex values (and, with ``cross``, Σ Re(x_earlier(t0) conj x_later(t0))) over exactly the t0 whose
        pairs the lag summed (at level k the samples 2^k·i, i <= seen − 1 − j), returned after the cross
        sums: a lag's S(t)/S(0) then compares one set of t0, so a start not yet stationary biases it only
        through the decay, not through its deficit (docs/methods/model.md §13)."""
        if p % 2 or p < 2:
            raise ValueError("p must be even and >= 2")
        self.R, self.m, self.L, self.p = R, m, int(levels), p
        self.w = w = 2 * m
        self.auto = m if auto is None else int(auto)
        if not 0 < self.auto <= m:
            raise ValueError(f"auto must be in 1..{m}, got {auto!r}")
        self.B = [max(1, block >> k) for k in range(self.L)]
        # history: rows 0..p-1 the last p samples before the block, rows p.. the block
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.float64, np.float32):
            raise ValueError(f"dtype must be float64 or float32, not {self.dtype}")
        self.H = [np.zeros((p + b, R, w), self.dtype) for b in self.B]
        self.fill = np.zeros(self.L, np.int64)       # samples in the current block
        self.acc = np.zeros((self.L, p, R, 2 * self.auto))
        self.count = np.zeros((self.L, p), np.int64)
        self.seen = np.zeros(self.L, np.int64)       # samples received per level
        self.n = 0                                   # samples pushed
        self.PER_REALISATION = {f"H{k}": 1 for k in range(self.L)} | {"acc": 2}
        self.cross = None
        if cross is not None:
            later, earlier = (range(m)[c] for c in cross)
            if len(later) != len(earlier) or not len(later):
                raise ValueError("cross: two non-empty ranges of equal length")
            self.cross = (slice(2 * later.start, 2 * later.stop), slice(2 * earlier.start, 2 * earlier.stop))
            self.accx = np.zeros((self.L, p, R, 2 * len(later)))
            self.PER_REALISATION["accx"] = 2
        self.own = int(own)
        if not 0 <= self.own <= self.auto:
            raise ValueError(f"own must be in 0..{self.auto}, got {own!r}")
        if self.own:
            # Σ over each level's samples of the own-t0 products (level 0: the zero lag acc[0, 0] itself)
            o, wx = 2 * self.own, self.accx.shape[-1] if self.cross else 0
            self.tot = np.zeros((self.L, R, o + wx))
            self.PER_REALISATION["tot"] = 1
            #: the own-t0 products: (columns of tot, factor columns, factor columns) — |x|² of the first own
            #: values, and with cross x_later·x_earlier
            self.own_pairs = [(slice(0, o), slice(0, o), slice(0, o))]
            if self.cross:
                self.own_pairs.append((slice(o, o + wx),) + self.cross)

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
            f = int(self.fill[k])
            self.H[k][self.p + f] = x
            self.fill[k] = f + 1
            self.seen[k] += 1
            if f + 1 == self.B[k]:
                self._flush(k, self.acc[k], self.count[k], self.accx[k] if self.cross else None,
                            self.tot[k] if self.own else None)
                self._shift(k)
            k += 1
        self.n += 1

    def _flush(self, k, acc, count, accx=None, tot=None):
        """Add the products of level k's current block to ``acc`` (p, R, 2·auto), ``count`` and, with
        ``cross``, the cross products to ``accx`` (p, R, wx); with ``own``, level k >= 1's equal-time products
        to ``tot`` (R, 2·own + wx).

        Every lag of a column chunk is one ``einsum`` over a strided view of the history (row s of lag j's
        view is row p − j + s of the history): the same products, summed in the same order, as one call per
        lag.  A lag with no valid products yet sums the history's initial zeros."""
        p, b = self.p, int(self.fill[k])
        if b == 0:
            return
        H3 = self.H[k]
        H = H3.reshape(p + self.B[k], -1)
        first = int(self.seen[k]) - b                # global index of the block's first sample
        j0 = 0 if k == 0 else p // 2
        nl = p - j0                                  # lags j0..p-1
        if self.auto == self.m:                      # every column: the realisations' columns as one
            self._auto(H, acc.reshape(p, -1), j0, nl, b)
        else:                                        # the first 2·auto columns of each realisation
            for r in range(self.R):
                self._auto(H3[:, r, :2 * self.auto], acc[:, r], j0, nl, b)
        if accx is not None:
            later, earlier = self.cross
            for r in range(self.R):
                accx[j0:, r] += np.einsum("sd,jsd->jd", H3[p:p + b, r, later],
                                          _lagged(H3[:, r, earlier], p - j0, nl, b))
        if tot is not None and k > 0:
            for c, x, y in self.own_pairs:
                tot[:, c] += np.einsum("srd,srd->rd", H3[p:p + b, :, x], H3[p:p + b, :, y])
        j = np.arange(j0, p)
        count[j0:] += np.maximum(first + b - np.maximum(first, j), 0)

    def _auto(self, H, acc, j0, nl, b):
        """acc[j0:] += the lag products of the 2-D history ``H`` (p + B, d) over its block of b rows."""
        p, D = self.p, H.shape[1]
        for c in range(0, D, self.CHUNK):
            cs = slice(c, min(c + self.CHUNK, D))
            acc[j0:, cs] += np.einsum("sd,jsd->jd", H[p:p + b, cs], _lagged(H[:, cs], p - j0, nl, b))

    def _shift(self, k):
        """The block's last p samples become the history (the block's rows are overwritten before use)."""
        b = int(self.fill[k])
        H = self.H[k]
        H[: self.p] = H[b:b + self.p].copy()
        self.fill[k] = 0

    def result(self):
        """(lags, sums, counts): lags (Q,) in samples, sums (R, Q, m) of Re products, counts (Q,).

        Partial blocks are included without changing the correlator's state.
        """
        lag, acc, count = self.totals()
        return self.arrange(lag, acc, count, (lag >= 0) & (count > 0))

    def arrange(self, lag, acc, count, use):
        """The slots ``use`` of (lag, acc, count) from :meth:`totals` (or differences of two calls) in
        lag order: (lags (Q,), sums (R, Q, m) of Re products, counts (Q,))."""
        order = np.argsort(lag[use], kind="stable")
        lags = lag[use][order]
        sums = acc[use][order]                                       # (Q, R, 2m) (+ cross columns)
        sums = sums.reshape(len(lags), self.R, -1, 2).sum(-1)        # Re(a conj b)
        return lags, np.moveaxis(sums, 1, 0), count[use][order]

    def totals(self):
        """(lags (L, p), sums (L, p, R, w), counts (L, p)) over every (level, lag) slot, partial
        blocks included, the correlator's state unchanged (differences of two calls are the sums
        over the samples in between)."""
        acc, count = self.acc.copy(), self.count.copy()
        accx = self.accx.copy() if self.cross else None
        tot = self.tot.copy() if self.own else None
        for k in range(self.L):
            self._flush(k, acc[k], count[k], accx[k] if self.cross else None, tot[k] if self.own else None)
        parts = [acc] + ([accx] if self.cross else []) + ([self._own_zero(acc, accx, tot)] if self.own else [])
        return self.lags(), np.concatenate(parts, axis=-1) if len(parts) > 1 else acc, count

    def _own_zero(self, acc, accx, tot):
        """Every (level, lag) slot's zero lag over its own t0 (L, p, R, 2·own + wx), from the level's total over
        its samples (``tot``, a copy :meth:`totals` made, overwritten at level 0 by the zero lag itself) less its
        last j samples, which the history holds (rows p + fill − j .. p + fill − 1; before the first sample it
        holds zeros, so a lag with no pairs gets 0)."""
        p, o = self.p, 2 * self.own
        out = np.zeros((self.L, p) + tot.shape[1:])
        tot[0, :, :o] = acc[0, 0, :, :o]
        if self.cross:
            tot[0, :, o:] = accx[0, 0]
        for k in range(self.L):
            f, H = int(self.fill[k]), self.H[k]
            newest = H[f + 1:p + f][::-1]                # rows p + f − 1 down to f + 1: the newest p − 1 samples
            prod = np.concatenate([np.multiply(newest[..., x], newest[..., y], dtype=np.float64)
                                   for _, x, y in self.own_pairs], axis=-1)
            tail = np.cumsum(prod, axis=0)               # tail[j − 1]: the newest j samples
            out[k, 0] = tot[k]
            out[k, 1:] = tot[k][None] - tail
        return out

    # ------------------------------------------------------------------ checkpoints
    def get_state(self) -> dict:
        st = {f"H{k}": h for k, h in enumerate(self.H)}
        st.update({"acc": self.acc, "count": self.count, "seen": self.seen, "fill": self.fill,
                   "n": np.int64(self.n)})
        if self.cross:
            st["accx"] = self.accx
        if self.own:
            st["tot"] = self.tot
        return st

    def set_state(self, st: dict) -> None:
        arrays = {f"H{k}": h for k, h in enumerate(self.H)}
        arrays.update({"acc": self.acc, "count": self.count, "seen": self.seen, "fill": self.fill})
        if self.cross:
            if "accx" not in st:
                raise ValueError("correlator state has no cross sums (accx)")
            arrays["accx"] = self.accx
        if self.own:
            if "tot" not in st:
                raise ValueError("correlator state has no own-t0 zero-lag sums (tot): a checkpoint of an older fvk")
            arrays["tot"] = self.tot
        for key, a in arrays.items():
            v = np.asarray(st[key])
            if v.shape != a.shape:
                raise ValueError(f"correlator state {key}: shape {v.shape} != {a.shape}")
            a[...] = v
        self.n = int(st["n"])


def _lagged(H, start, nl, b):
    """Read-only view V (nl, b, d) of the 2-D history ``H`` with V[i, s] = H[start − i + s] (lag j0 + i)."""
    s0, s1 = H.strides
    return np.lib.stride_tricks.as_strided(H[start:], shape=(nl, b, H.shape[1]), strides=(-s0, s0, s1),
                                           writeable=False)


class StaticAccumulator:
    """Σ_samples |ξ_n|² per realisation (lag 0 only)."""

    PER_REALISATION = {"acc": 0}

    def __init__(self, R: int, m: int):
        self.R, self.m = R, m
        self.acc = np.zeros((R, 2 * m))
        self.n = 0
        self._tmp = np.empty((R, 2 * m))

    def push(self, x: np.ndarray) -> None:
        np.multiply(x, x, out=self._tmp, dtype=np.float64)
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


class Poisson:
    """Poisson-equation (internal) control variate of S_n(0) = E|ξ_n|².

    For the chain ξ_{k+1} = B_k + σ_n Z_k (B_k a function of ξ_k, Z_k independent of ξ_k with
    E|Z|² = 1) and u_n(ξ) = c_n |ξ_n|², each sampled step k adds

        A += |ξ_k|²,    D += c_n (|ξ_{k+1}|² − |ξ_k|² − 2 Re(conj(B_k) σZ_k) − (|σZ_k|² − σ_n²)),

    whose D-term is u(ξ_{k+1}) − u(ξ_k) minus a martingale increment: E[D-term] = 0 exactly in the
    stationary law, for any scheme, dt and c_n.  With c_n = 1/(1 − e^{−2Γ_n dt}) and B_k the noise-free
    part of the step (eem: the term is then c_n(|B_k|² + σ_n² − |ξ_k|²)), (A + D)/n removes the
    Ornstein–Uhlenbeck part of the fluctuations of A/n: in the linear scene at Γ_n = the scheme's own
    rate it is |n|²/(2Γ_n) for every sample, with zero variance.  (A + β D)/n is unbiased for any β.

    The sums are kept apart, per realisation and per (re, im) component in float64, and combined in
    :meth:`result`: Σ|ξ_k|², Σ(|ξ_{k+1}|² − |ξ_k|²) (a difference per sample, so no cancellation between
    large sums), Σ Re(conj(a_k) Z_k) and Σ|Z_k|², each on the whole compact layout of ``size`` values
    (R, 2·size; the m modes at the flat indices ``idx`` are taken in :meth:`result`), with
    a_k = B_k + σZ_k the step's array that carries its noise (2 Re(conj(B)σZ) + |σZ|² = 2σ Re(conj(a) Z) − σ²|Z|²).
    The engine hands over the squares of the states it has already sampled (:meth:`start`, :meth:`end`) and the
    step's a and Z as they are (:meth:`step`): a few vector operations per step.
    """

    PER_REALISATION = {"poisson_sq": 0, "poisson_dsq": 0, "poisson_aZ": 0, "poisson_ZZ": 0}

    def __init__(self, R: int, c, sigma, idx, size: int):
        self.c = np.asarray(c, float)              # (m,)
        self.sigma = np.asarray(sigma, float)      # (m,): σ in the state's precision, as the step uses it
        self.idx = np.asarray(idx)                 # (m,) flat indices of the modes in the compact layout
        self.R, self.m = R, self.c.shape[0]
        w = 2 * size
        self.sq, self.dsq = np.zeros((R, w)), np.zeros((R, w))
        self.aZ, self.ZZ = np.zeros((R, w)), np.zeros((R, w))
        self.n = 0
        self._sq0 = None
        self._tmp = np.empty((R, w))
        self._tmpc = np.empty((R, w))

    def start(self, sq) -> None:
        """A sampled step begins from the state whose (re², im²) are ``sq`` (R, 2·size)."""
        self.sq += sq
        self._sq0 = sq

    def step(self, a, z) -> None:
        """The step's array a carrying its noise and its standard normals z, compact (R, size) complex (host)."""
        R = self.R
        av, zv = a.reshape(R, -1).view(a.real.dtype), z.reshape(R, -1).view(np.float64)
        np.multiply(av, zv, out=self._tmpc)
        self.aZ += self._tmpc
        np.multiply(zv, zv, out=self._tmpc)
        self.ZZ += self._tmpc
        self.n += 1

    def end(self, sq) -> None:
        """The step ended in the state whose squares are ``sq`` (not the array given to :meth:`start`)."""
        np.subtract(sq, self._sq0, out=self._tmp)
        self.dsq += self._tmp
        self._sq0 = None

    def result(self):
        """(A sums (R, m), D sums (R, m), samples n)."""
        pair = lambda x: x.reshape(self.R, -1, 2).sum(-1)
        modes = lambda x: pair(x)[:, self.idx]
        s = self.sigma
        D = self.c * (modes(self.dsq) - 2 * s * modes(self.aZ) + s * s * modes(self.ZZ) + self.n * (s * s))
        return modes(self.sq), D, self.n

    def get_state(self) -> dict:
        return {"poisson_sq": self.sq, "poisson_dsq": self.dsq, "poisson_aZ": self.aZ, "poisson_ZZ": self.ZZ,
                "poisson_n": np.int64(self.n)}

    def set_state(self, st: dict) -> None:
        for key, a in (("poisson_sq", self.sq), ("poisson_dsq", self.dsq), ("poisson_aZ", self.aZ),
                       ("poisson_ZZ", self.ZZ)):
            v = np.asarray(st[key])
            if v.shape != a.shape:
                raise ValueError(f"Poisson state {key}: shape {v.shape} != {a.shape}")
            a[...] = v
        self.n = int(st["poisson_n"])


def internal_estimate(S_plain, S_cross, S_poisson, decay, plain_zero=None, cross_zero=None):
    """The internal control-variate estimate of S(t) (docs/methods/model.md §13), lags on axis 0:

        S_plain(t) − (X(t) − e X₀(t)) + e (S_poisson − P₀(t)),   e = ``decay`` = e^{−Γt} (broadcastable),

    with X = ``S_cross`` = Re<ξ(t0) conj ζ(t0 + t)>, and P₀(t) = <|ξ(t0)|²>, X₀(t) = Re<ξ(t0) conj ζ(t0)> over
    the lag's own t0 (``plain_zero``, ``cross_zero``; default the zero lag over all t0, as run files without
    S_plain_zero have it); S_poisson exactly at t = 0."""
    P0 = S_plain[:1] if plain_zero is None else plain_zero
    X0 = S_cross[:1] if cross_zero is None else cross_zero
    S = S_plain - (S_cross - decay * X0) + decay * (S_poisson[None] - P0)
    S[0] = S_poisson
    return S
