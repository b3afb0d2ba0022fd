"""Numerics: arrays in, arrays out (no files, no MPI, no configuration objects).

lattice      modes, the compact (half-plane) and centred layouts, shells, fast grid sizes
fft          FFTW plans (numpy fallback), wisdom
nonlinear    the exact cubic term N[ξ] and the stretching energy
noise        per-realisation seeded streams of conserved noise
integrators  the scheme registry (eem, etd2, eem-sce), φ-functions, exact OU coefficients
correlator   on-the-fly multi-tau (with cross sums) and static accumulators, the Poisson estimator
"""
