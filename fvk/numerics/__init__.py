"""Numerics: arrays in, arrays out (no files, no MPI, no configuration objects).

lattice      modes, layouts (compact/full/half), shells, fast grid sizes
fft          FFTW plans (numpy fallback), wisdom
nonlinear    the exact cubic term N[ξ] and the stretching energy
noise        per-realisation seeded streams of conserved noise
integrators  the scheme registry (eem, etd2, eem-sce), φ-functions, exact OU coefficients
correlator   on-the-fly multi-tau and static accumulators
"""
