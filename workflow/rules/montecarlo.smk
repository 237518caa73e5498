# Monte Carlo distribution of the metrics against the specification limit
# (yield, ppm, Cpk), next to the worst-case and RSS stacks of the local
# sensitivities; and the yield of every limit and of all jointly, with intervals.


rule montecarlo:
    input:
        scenario=rules.resolve_scenario.output[0],
        results=f"{RESULTS}/{{scenario}}/results_montecarlo.parquet",
        local=rules.local.output[0],
    output:
        f"{RESULTS}/{{scenario}}/montecarlo_summary.parquet",
        yields=f"{RESULTS}/{{scenario}}/montecarlo_yield.parquet",
    log:
        f"{LOGS}/{{scenario}}/montecarlo.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/montecarlo.py"
