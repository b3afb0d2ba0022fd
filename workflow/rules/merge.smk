# All runs -> S(g, seed, n, t) and S_mode(g, seed, nx, ny, t).


rule merge:
    input:
        all_runs(),
    output:
        PATHS["merged"],
    log:
        PATHS["log_merge"],
    conda:
        ENV
    resources:
        mem_mb=4000,
        runtime=10,
    params:
        fvk=FVK,
    shell:
        "{params.fvk} merge --runs {input:q} --out {output:q} --force > {log:q} 2>&1"
