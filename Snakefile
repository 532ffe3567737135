# wsrl: warm-start off-policy RL study.
#   snakemake -j2                                  the default study (config/config.yaml)
#   snakemake -j2 --configfile config/smoke.yaml   the CI-sized smoke study
#   snakemake -j2 results/panels/HalfCheetah-v5/4000/bc/tables/table1.md   one panel (env, level, source)
#   snakemake -j2 results/envs/HalfCheetah-v5/summary.parquet   one environment's tables
# The rules live in workflow/rules/, the code they call in wsrl/ (python -m wsrl <stage>).

from pathlib import Path

from snakemake.exceptions import WorkflowError

from wsrl import config as study_config
from wsrl import grid
from wsrl.methods import MethodError

if not workflow.overwrite_configfiles:
    configfile: Path(workflow.basedir) / "config" / "config.yaml"

# Validate before any job starts: a bad key or value stops here and names the key. The files are read
# again strictly (Snakemake's YAML reader lets a key given twice win silently).
try:
    for path in workflow.overwrite_configfiles or [Path(workflow.basedir) / "config" / "config.yaml"]:
        study_config.read_yaml(Path(path))
    STUDY = study_config.validate(dict(config))
except (study_config.ConfigError, MethodError) as error:
    raise WorkflowError(str(error))

report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/experts.smk"
include: "workflow/rules/warmstart.smk"
include: "workflow/rules/results.smk"
include: "workflow/rules/diagnostics.smk"


rule all:
    default_target: True
    input:
        grid.all_targets(STUDY),


# While the study is incomplete, results/partial/index.md says which panels are built (common.smk).
onsuccess:
    merge_panels(failed=False)


onerror:
    merge_panels(failed=True)
