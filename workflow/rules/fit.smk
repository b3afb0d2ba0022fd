# Decay rates with seed-to-seed errors, SCE comparison and the paper's C(g) fits.


rule fit:
    input:
        merged=PATHS["merged"],
        theory=expand(PATHS["theory"], g=G),
    output:
        PATHS["fits"],
    log:
        PATHS["log_fit"],
    params:
        fvk=FVK,
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        ENV
    shell:
        "{params.fvk} fit --merged {input.merged} --theory {input.theory} --out {output} > {log} 2>&1"
