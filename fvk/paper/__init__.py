"""The analysis of the paper's experiment, from committed data: each module one ``fvk paper`` subcommand.

fvk.paper.table       the paper's result per g (quasi-linearity, C, κ; at dt -> 0), README's headline table
fvk.paper.ladder      the K ladder: fits per lattice, the fixed-n test of the ln(n/n_max) term, figures
fvk.paper.budget      error and cost of a configuration against the paper's own budget (the "0.056")
fvk.paper.compare     two sweeps of one lattice against each other, shell by shell
fvk.paper.cv          the estimators' variances measured on production runs (the budget's variance constants)
fvk.paper.pairs       dt pairs joined along g, start-bias studies along their pairs
fvk.paper.startbias   the start's bias of S(0) from coupled starts beside the plain burn-in model
fvk.paper.startscale  the start's variance scale per g from a sweep's fits
fvk.paper.dtextrap    Γ^stat/Γ^dyn and the rates as dt -> 0 from coupled time-step ladders
fvk.paper.sce         the lattice SCE's fitted A(g), B(g) against the paper's series
fvk.paper.continuum   the fixed-shell K -> ∞ limits of the K ladder
fvk.paper.localrate   the local decay rate against t and Γ^dyn fitted from later starts

``fvk paper embed`` (fvk.cli.embed) re-makes the docs' tables in place from these commands.
Every function takes datasets or paths and returns text or datasets; printing is left to ``run(args)``.
Errors a user can cause are :class:`PaperError` (one line, exit 2 on the command line).
"""


class PaperError(ValueError):
    """A bad input of an ``fvk paper`` command (a missing file, files that do not match)."""


#: the K ladder's published fits, square first (K = 20 is the paper's own)
LADDER_FITS = ["results/ladder/k10/gamma.nc", "results/ladder/k14/gamma.nc", "results/paper/gamma.nc",
               *(f"results/ladder/k28/g{g}/gamma.nc" for g in ("0", "0.01", "0.1", "1")),
               "results/ladder/k34/g0/gamma.nc",
               "results/ladder/disk_k10/gamma.nc",
               "results/ladder/disk_k14/gamma.nc"]
#: the kind of a sweep's fits file (fvk.io.open_input checks the title), as fvk.sweep.fit writes it
from fvk.sweep.layout import FITS_KIND as FITS  # noqa: E402  (for the fvk paper modules)

__all__ = ["PaperError", "LADDER_FITS", "FITS"]
