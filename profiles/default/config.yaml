# The workflow profile Snakemake uses by default (profiles/default/ next to the Snakefile):
# plain `snakemake` runs the default study on a workstation as `snakemake -j2` did, plus the
# usual flags. A cluster profile (--profile profiles/slurm) adds to it; keys set here win over
# the same keys there, so nothing here is cluster-specific.
cores: 2                 # parallel jobs of 1 torch thread each (config.torch_threads)
rerun-incomplete: true   # a killed job's partial outputs are rebuilt (its run resumes: docs/cluster.md)
keep-going: true         # one failing run does not stop the others
printshellcmds: true
show-failed-logs: true
