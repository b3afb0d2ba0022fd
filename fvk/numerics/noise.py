"""Conserved noise, one seeded stream per realisation.

    <η_n(t) η_n'(t')> = |n|² δ_{n,−n'} δ(t − t')

Each realisation r draws from ``Generator(PCG64(SeedSequence(seed, spawn_key=(r,))))``,
so its trajectory depends only on (seed, r), never on how realisations are grouped into
batches or spread over MPI ranks.  Draws are made ``chunk`` steps at a time (one Python
call per realisation per chunk, none per step); a stream consumed in chunks gives the
same numbers as one consumed step by step (tests/test_integrators.py::test_noise_chunking_invariant).

This module returns *standard* complex normals Z (E|Z|² = 1, Hermitian on the ny = 0
column, zero at the origin); integrators scale them by the per-mode amplitude.
"""

from __future__ import annotations

import numpy as np

from fvk.numerics.lattice import Lattice

__all__ = ["NoiseSource", "realisation_generator"]

#: steps of noise drawn per call of each realisation's generator
DEFAULT_CHUNK = 64


def realisation_generator(seed: int, index: int) -> np.random.Generator:
    """The generator of realisation ``index`` of a run with ``seed``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=(int(index),))))


class NoiseSource:
    """Standard complex normal increments for a batch of realisations.

    Parameters
    ----------
    lattice : Lattice
    seed : int
    indices : sequence of int, length R
        Global realisation indices held by this batch.
    chunk : int
        Steps drawn per generator call.
    """

    def __init__(self, lattice: Lattice, seed: int, indices, chunk: int = DEFAULT_CHUNK):
        self.lat = lattice
        self.seed = int(seed)
        self.indices = [int(i) for i in indices]
        self.chunk = int(chunk)
        self.gens = [realisation_generator(seed, i) for i in self.indices]
        self._shape = (len(self.indices),) + lattice.shape
        # realisation-major, so each generator fills one contiguous block in place
        self._buf = np.empty((len(self.indices), self.chunk) + lattice.shape, np.complex128)
        self._pos = self.chunk          # buffer empty
        self._before = None             # the generators' states before the buffer's chunk was drawn

    def _refill(self):
        self._before = [g.bit_generator.state for g in self.gens]
        for r, g in enumerate(self.gens):
            g.standard_normal(out=self._buf[r].view(np.float64))      # (re, im) interleaved
        self._buf *= np.sqrt(0.5)
        self.lat.hermitian_column(self._buf)
        self._pos = 0

    def next(self) -> np.ndarray:
        """Z for one step, complex, shape (R, 2K+1, K+1). Valid until the next call."""
        if self._pos == self.chunk:
            self._refill()
        z = self._buf[:, self._pos]
        self._pos += 1
        return z

    # ------------------------------------------------------------------ checkpoints
    @property
    def at_chunk_boundary(self) -> bool:
        return self._pos == self.chunk

    def get_state(self) -> list[dict]:
        """Per-realisation generator states, at any step: inside a chunk, the state the chunk was drawn from with
        the position in it (``fvk_chunk_pos``; :meth:`set_state` draws the chunk again), so a run can stop and
        resume at any step with the same noise."""
        if self.at_chunk_boundary:
            return [g.bit_generator.state for g in self.gens]
        return [{**st, "fvk_chunk_pos": self._pos} for st in self._before]

    def set_state(self, states: list[dict]) -> None:
        if len(states) != len(self.gens):
            raise ValueError("wrong number of generator states")
        pos = {int(s.get("fvk_chunk_pos", self.chunk)) for s in states}
        if len(pos) != 1 or not 0 < min(pos) <= self.chunk:
            raise ValueError(f"generator states at different or impossible chunk positions {sorted(pos)}")
        for g, s in zip(self.gens, states):
            g.bit_generator.state = {k: v for k, v in s.items() if k != "fvk_chunk_pos"}
        self._pos = self.chunk
        p = pos.pop()
        if p < self.chunk:
            self._refill()
            self._pos = p
