# Decay rates with seed-to-seed errors, SCE comparison and the paper's C(g) fits.


rule fit:
    input:
        merged=f"{RESULTS}/merged/S.nc",
        theory=expand(f"{RESULTS}/theory/g{{g}}.nc", g=G),
    output:
        f"{RESULTS}/fits/gamma.nc",
    log:
        f"{RESULTS}/logs/fit.log",
    params:
        fvk=FVK,
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        ENV
    shell:
        "{params.fvk} fit --merged {input.merged} --theory {input.theory} --out {output} > {log} 2>&1"
