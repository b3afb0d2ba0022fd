# fvk sweep: g x seeds fan-out -> per-run NetCDF -> merged S(g, seed, n, t) -> fits vs SCE -> figures.
# Usage: snakemake --cores 2            (default config, config/config.yaml)
#        snakemake --cores 2 --configfile config/paper.yaml
from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/theory.smk"
include: "workflow/rules/merge.smk"
include: "workflow/rules/fit.smk"
include: "workflow/rules/plots.smk"
include: "workflow/rules/studies.smk"


rule all:
    default_target: True
    input:
        all_targets(),
