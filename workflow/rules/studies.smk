# Studies: error against run time and the stability map (snakemake --cores 2 studies).
# Parameters: config/studies.yaml (its own file; the sweep's config is not involved).
STUDIES = f"{RESULTS}/studies"
STUDY_CONFIG = config.get("studies_config", "config/studies.yaml")
STUDY_FILES = {
    "error": "error_vs_runtime",
    "linear": "linear_scene",
    "statistics": "stat_error_vs_T",
    "precision": "precision",
    "stability": "stability",
    "cv": "control_variate",
    "burnin": "burnin",
    "dtpair": "dt_pair",
    "startbias": "start_bias",
}
REPORTED = ("error", "linear", "statistics", "stability", "precision")
from snakemake.exceptions import WorkflowError  # noqa: E402

from fvk.studies import STUDIES as _KINDS  # noqa: E402

if set(STUDY_FILES) != set(_KINDS):
    raise WorkflowError(
        f"studies.smk names {sorted(STUDY_FILES)}, fvk.studies has {sorted(_KINDS)}"
    )


rule study:
    input:
        STUDY_CONFIG,
    output:
        f"{STUDIES}/{{study}}.nc",
    log:
        f"{STUDIES}/logs/{{study}}.log",
    wildcard_constraints:
        study="|".join(STUDY_FILES.values()),
    conda:
        ENV
    resources:
        mem_mb=2000,
        runtime=120,
    params:
        kind=lambda wc: next(k for k, v in STUDY_FILES.items() if v == wc.study),
        fvk=FVK,
    shell:
        "{params.fvk} study {params.kind} --config {input:q} --out {output:q} > {log:q} 2>&1"


rule studies:
    input:
        **{k: f"{STUDIES}/{STUDY_FILES[k]}.nc" for k in REPORTED + ("cv", "burnin")},
    output:
        report(
            f"{STUDIES}/work_precision.png",
            caption="../report/studies.rst",
            category="Studies",
        ),
        report(
            f"{STUDIES}/stability_map.png",
            caption="../report/studies.rst",
            category="Studies",
        ),
        report(
            f"{STUDIES}/stat_error_vs_T.png",
            caption="../report/studies.rst",
            category="Studies",
        ),
        report(
            f"{STUDIES}/control_variate.png",
            caption="../report/studies.rst",
            category="Studies",
        ),
        summary=f"{STUDIES}/summary.md",
    log:
        f"{STUDIES}/logs/report.log",
    conda:
        ENV
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        fvk=FVK,
        outdir=lambda wc, output: os.path.dirname(output.summary),
    shell:
        "{params.fvk} study report --error {input.error:q} --linear {input.linear:q} "
        "--statistics {input.statistics:q} --stability {input.stability:q} --precision {input.precision:q} --cv {input.cv:q} "
        "--out {params.outdir:q} > {log:q} 2>&1"
