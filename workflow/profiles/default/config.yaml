# Local runs: `snakemake` picks this profile up by itself.
cores: 2
printshellcmds: false
rerun-incomplete: true
keep-going: false
latency-wait: 5
