# Entry point: `snakemake --cores 2` from the repository root runs the default
# study of config/config.yaml; `--configfile config/full.yaml` the paper-scale one.
# The workflow itself lives in workflow/ (standard Snakemake layout).


include: "workflow/Snakefile"


# An included file's default_target does not carry over to the including one,
# so the default target is restated here: everything rule `all` asks for.
rule default:
    input:
        rules.all.input,
    default_target: True
