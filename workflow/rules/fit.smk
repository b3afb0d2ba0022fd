# Decay rates with seed-to-seed errors, SCE comparison and the paper's C(g) fits.


rule fit:
    input:
        merged=PATHS["merged"],
        theory=expand(PATHS["theory"], g=G),
        dt_bias=[config["dt_bias"]] if config.get("dt_bias") else [],
    output:
        PATHS["fits"],
    log:
        PATHS["log_fit"],
    conda:
        ENV
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        fvk=FVK,
        dt_bias=lambda wc, input: (
            f"--dt-bias {shlex.quote(input.dt_bias[0])}" if input.dt_bias else ""
        ),
    shell:
        "{params.fvk} fit --merged {input.merged:q} --theory {input.theory:q} {params.dt_bias} --out {output:q} --force > {log:q} 2>&1"
