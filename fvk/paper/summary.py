"""A published result's summary (the text of ``fvk plot``'s summary.txt) from its fits alone, as the fenced block
its README.md quotes: ``fvk paper summary --fits results/paper/gamma.nc`` (``fvk paper embed`` keeps the READMEs
equal to it)."""


def run(a) -> int:
    from fvk.io import open_input
    from fvk.paper import FITS
    from fvk.sweep.plots import summary

    with open_input(a.fits, "--fits", FITS) as f:
        print("```\n" + summary(f.load()).strip() + "\n```")
    return 0
