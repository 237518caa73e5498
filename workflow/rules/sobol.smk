# Sobol' indices with bootstrap confidence intervals and their convergence
# over nested base sizes; comparison with the linearised variance budget.


rule sobol:
    input:
        scenario=rules.resolve_scenario.output[0],
        design=f"{RESULTS}/{{scenario}}/design_sobol.parquet",
        results=f"{RESULTS}/{{scenario}}/results_sobol.parquet",
    output:
        indices=f"{RESULTS}/{{scenario}}/sobol_indices.parquet",
        convergence=f"{RESULTS}/{{scenario}}/sobol_convergence.parquet",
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
        f"{RESULTS}/{{scenario}}/linear_vs_sobol.parquet",
    log:
        f"{LOGS}/{{scenario}}/linear_vs_sobol.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/linear_vs_sobol.py"
