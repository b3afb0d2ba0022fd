"""The studies page's measured sections (docs: results/studies) from the committed study files, as the study report
words them (fvk.studies.report):

    fvk paper studies --section linear|statistics|precision|stability [--studies results/studies]     (seconds)

* linear: the linear scene against exact OU (linear_scene.nc, ``fvk study linear``);
* statistics: the statistical error against run time and where it meets the time-step bias (stat_error_vs_T.nc and
  error_vs_runtime.nc, ``fvk study statistics``);
* precision: single against double precision on the same noise (precision.nc, ``fvk study precision``);
* stability: the observed/predicted stability limits (stability.nc, ``fvk study stability``).
"""

from __future__ import annotations

import os

#: section: the study files it reads
FILES = {"linear": ("linear_scene.nc",), "statistics": ("stat_error_vs_T.nc", "error_vs_runtime.nc"),
         "precision": ("precision.nc",), "stability": ("stability.nc",)}


def run(a) -> int:
    import xarray as xr

    from fvk.studies import report

    paths = [os.path.join(a.studies, f) for f in FILES[a.section]]
    for p in paths:
        if not os.path.isfile(p):
            raise ValueError(f"--studies: no {p} (fvk study {a.section} --config config/studies.yaml --out {p})")
    ds = [xr.open_dataset(p) for p in paths]
    lines = {"linear": report.linear_lines, "statistics": report.statistics_lines,
             "precision": report.precision_lines, "stability": report.stability_lines}[a.section](*ds)
    print("\n".join(lines).strip("\n"))
    return 0
