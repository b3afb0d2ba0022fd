# Lattice SCE theory on the simulation's lattice (every theory option the config sets), one file per g.


rule theory:
    output:
        PATHS["theory"],
    log:
        PATHS["log_theory"],
    conda:
        ENV
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        fvk=FVK,
        options=theory_options(),
    shell:
        "{params.fvk} theory {params.options} --g {wildcards.g} --out {output:q} --force > {log:q} 2>&1"
