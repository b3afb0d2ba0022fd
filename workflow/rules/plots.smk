# The paper's four figures plus simulation vs SCE, registered for `snakemake --report`.


rule plots:
    input:
        merged=f"{RESULTS}/merged/S.nc",
        fits=f"{RESULTS}/fits/gamma.nc",
    output:
        fig1=report(f"{RESULTS}/figures/fig1_S_t.png", caption="../report/fig1.rst", category="Figures"),
        fig2=report(f"{RESULTS}/figures/fig2_gamma_dyn.png", caption="../report/fig2.rst", category="Figures"),
        fig3=report(f"{RESULTS}/figures/fig3_gamma_g0.png", caption="../report/fig3.rst", category="Figures"),
        fig4=report(f"{RESULTS}/figures/fig4_ratio.png", caption="../report/fig4.rst", category="Figures"),
        fig5=report(f"{RESULTS}/figures/fig5_sce.png", caption="../report/fig5.rst", category="Figures"),
        fig6=report(f"{RESULTS}/figures/fig6_anisotropy.png", caption="../report/fig6.rst", category="Figures"),
        summary=f"{RESULTS}/summary.txt",
    log:
        f"{RESULTS}/logs/plots.log",
    params:
        fvk=FVK,
        outdir=lambda wc, output: os.path.dirname(output.fig1),
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        ENV
    shell:
        "{params.fvk} plot --merged {input.merged} --fits {input.fits} --outdir {params.outdir} "
        "--summary {output.summary} > {log} 2>&1"
