# Monte Carlo distribution of the metrics against the specification limit
# (yield, ppm, Cpk), next to the worst-case and RSS stacks of the local
# sensitivities; and the yield of every limit and of all jointly, with intervals.


rule montecarlo:
    input:
        scenario=rules.resolve_scenario.output[0],
        results=f"{RESULTS}/{{scenario}}/results_montecarlo.parquet",
        local=rules.local.output[0],
    output:
        report(
            f"{RESULTS}/{{scenario}}/montecarlo_summary.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Tables",
        ),
        yields=report(
            f"{RESULTS}/{{scenario}}/montecarlo_yield.parquet",
            caption="../report/yield.rst",
            category="{scenario}",
            subcategory="Tables",
        ),
    message:
        "Monte Carlo yield against the specification, scenario {wildcards.scenario}"
    log:
        f"{LOGS}/{{scenario}}/montecarlo.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/montecarlo.py"


rule montecarlo_acceptance:
    """The spread of the acceptance figures (lost motion, torsional rigidity) over the
    Monte Carlo units, for a scenario with an acceptance section; their limits are in
    montecarlo_yield."""
    input:
        scenario=rules.resolve_scenario.output[0],
        results=f"{RESULTS}/{{scenario}}/results_montecarlo.parquet",
    output:
        report(
            f"{RESULTS}/{{scenario}}/montecarlo_acceptance.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Tables",
        ),
    message:
        "Monte Carlo spread of the acceptance figures, scenario {wildcards.scenario}"
    log:
        f"{LOGS}/{{scenario}}/montecarlo_acceptance.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/montecarlo_acceptance.py"
