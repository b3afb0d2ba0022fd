# The paper's four figures plus simulation vs SCE and the anisotropy, registered for `snakemake --report`.


rule plots:
    input:
        merged=PATHS["merged"],
        fits=PATHS["fits"],
    output:
        # one output per declared figure (fvk.sweep.plots.FIGURES), caption report/figN.rst
        **{
            name.split("_")[0]: report(
                f"{PATHS['figures']}/{name}.png",
                caption=f"../report/{name.split('_')[0]}.rst",
                category="Figures",
            )
            for name in FIGURES
        },
        summary=report(
            PATHS["summary"], caption="../report/summary.rst", category="Summary"
        ),
    log:
        PATHS["log_plots"],
    conda:
        ENV
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        fvk=FVK,
        outdir=lambda wc, output: os.path.dirname(output.fig1),
    shell:
        "{params.fvk} plot --merged {input.merged:q} --fits {input.fits:q} --out {params.outdir:q} "
        "--summary {output.summary:q} --force > {log:q} 2>&1"
