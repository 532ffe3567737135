"""Pipeline stages, one module per Snakemake rule family."""
