# Sobol' indices with bootstrap confidence intervals and their convergence
# over nested base sizes; comparison with the linearised variance budget.


rule sobol:
    input:
        scenario=rules.resolve_scenario.output[0],
        design=f"{RESULTS}/{{scenario}}/design_sobol.parquet",
        results=f"{RESULTS}/{{scenario}}/results_sobol.parquet",
    output:
        indices=report(
            f"{RESULTS}/{{scenario}}/sobol_indices.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Tables",
        ),
        convergence=report(
            f"{RESULTS}/{{scenario}}/sobol_convergence.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Tables",
        ),
    message:
        "Sobol' indices and their convergence, scenario {wildcards.scenario}"
    log:
        f"{LOGS}/{{scenario}}/sobol.log",
    benchmark:
        f"{RESULTS}/{{scenario}}/benchmarks/sobol.tsv"
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/sobol.py"


rule linear_vs_sobol:
    input:
        scenario=rules.resolve_scenario.output[0],
        local=rules.local.output[0],
        indices=rules.sobol.output.indices,
    output:
        report(
            f"{RESULTS}/{{scenario}}/linear_vs_sobol.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Tables",
        ),
    message:
        "Linear variance budget against Sobol' indices, scenario {wildcards.scenario}"
    log:
        f"{LOGS}/{{scenario}}/linear_vs_sobol.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/linear_vs_sobol.py"
