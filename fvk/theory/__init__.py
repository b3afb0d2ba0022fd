"""Theory: the self-consistent expansion on the lattice and the paper's asymptotic form.

sce      lattice SCE solver (FFT convolutions, dense-sum oracle), A(g), B(g), asymptotic fit
tables   the table of fitted (A, B) against the paper's series (``python -m fvk.theory``)
"""
