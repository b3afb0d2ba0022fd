# Lattice SCE theory at the simulation's K and cutoff, one file per g.


rule theory:
    output:
        f"{RESULTS}/theory/g{{g}}.nc",
    log:
        f"{RESULTS}/logs/theory/g{{g}}.log",
    params:
        fvk=FVK,
        K=config["K"],
        cutoff=config.get("cutoff", "square"),
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        ENV
    shell:
        "{params.fvk} theory --K {params.K} --g {wildcards.g} --cutoff {params.cutoff} --out {output} > {log} 2>&1"
