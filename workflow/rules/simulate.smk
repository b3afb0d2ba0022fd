# One simulation per (g, seed); an MPI job over config["ranks"] ranks.  A job cut off
# mid-run leaves its checkpoint (not an output, so Snakemake keeps it); re-running the
# same command resumes it.  A job that ran on to its end after snakemake itself was
# interrupted wrote a complete run file (atomic rename) that Snakemake marks incomplete:
# `snakemake --cleanup-metadata FILE` keeps it (docs/guide/sweep.md).


rule simulate:
    output:
        run=run_paths(RESULTS, "{g}", "{seed}")["run"],
    log:
        run_paths(RESULTS, "{g}", "{seed}")["log"],
    conda:
        ENV
    threads: config["ranks"]
    resources:
        # tasks: MPI ranks; mpi: the launcher (workflow/profiles/slurm replaces it by srun)
        tasks=config["ranks"],
        mpi="mpiexec" if config["ranks"] > 1 else "",
        cpus_per_task=1,
        mem_mb=2000,
        runtime=60,
    params:
        options=simulate_options(),
        per_g=lambda wc: per_g_options(wc.g),
        checkpoint=lambda wc: run_paths(RESULTS, wc.g, wc.seed)["checkpoint"],
        every=config.get("checkpoint_every", CHECKPOINT_EVERY),
        fvk=lambda wc, threads, resources: fvk_launch(threads, resources.mpi),
    shell:
        "{params.fvk} simulate {params.options} {params.per_g} --g {wildcards.g} --seed {wildcards.seed} "
        "--checkpoint {params.checkpoint:q} --checkpoint-every {params.every} --progress-every 30 "
        "--out {output.run:q} --force > {log:q} 2>&1"


rule slim:
    """A run kept as a slim run file under keep_runs (committed for the paper's sweep)."""
    input:
        run_paths(RESULTS, "{g}", "{seed}")["run"],
    output:
        kept_path(str(KEEP), "{g}", "{seed}"),
    log:
        PATHS["log_slim"],
    conda:
        ENV
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        fvk=FVK,
    shell:
        "{params.fvk} slim --run {input:q} --out {output:q} --force > {log:q} 2>&1"
