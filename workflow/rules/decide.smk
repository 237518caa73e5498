# Deciding tolerances, for the scenarios whose file has the section (docs/analyses.md):
#   surrogate   polynomial chaos per metric (Saltelli runs; validated on the Monte Carlo
#               runs), its Sobol' indices beside SALib's;
#   rare_event  P(out of spec) per limit and jointly by importance sampling of the true
#               model around the surrogate's FORM design points;
#   allocation  least-cost widths meeting the target on a surrogate over a range of
#               scales (its own design of runs), verified on the true model.
# Their figures (surrogate_sobol, allocation_path) are rule plot's (plots.smk); tables and
# figures are in the HTML report (snakemake --report), captioned by workflow/report/.


rule surrogate:
    message:
        "Fitting the polynomial-chaos surrogate of scenario {wildcards.scenario}"
    input:
        scenario=rules.resolve_scenario.output[0],
        design_sobol=f"{RESULTS}/{{scenario}}/design_sobol.parquet",
        results_sobol=f"{RESULTS}/{{scenario}}/results_sobol.parquet",
        design_montecarlo=f"{RESULTS}/{{scenario}}/design_montecarlo.parquet",
        results_montecarlo=f"{RESULTS}/{{scenario}}/results_montecarlo.parquet",
        indices=rules.sobol.output.indices,
    output:
        table=report(
            f"{RESULTS}/{{scenario}}/surrogate.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Decisions",
        ),
        sobol=report(
            f"{RESULTS}/{{scenario}}/surrogate_sobol.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Decisions",
        ),
    log:
        f"{LOGS}/{{scenario}}/surrogate.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/decide.py"


rule rare_event:
    message:
        "Yield at ppm of scenario {wildcards.scenario} (importance sampling of the model, threads: {threads})"
    input:
        scenario=rules.resolve_scenario.output[0],
        design_sobol=f"{RESULTS}/{{scenario}}/design_sobol.parquet",
        results_sobol=f"{RESULTS}/{{scenario}}/results_sobol.parquet",
        design_montecarlo=f"{RESULTS}/{{scenario}}/design_montecarlo.parquet",
        results_montecarlo=f"{RESULTS}/{{scenario}}/results_montecarlo.parquet",
    output:
        report(
            f"{RESULTS}/{{scenario}}/rare_event.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Decisions",
        ),
    threads: config["threads"]["simulate"]
    log:
        f"{LOGS}/{{scenario}}/rare_event.log",
    benchmark:
        f"{RESULTS}/{{scenario}}/benchmarks/rare_event.tsv"
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/decide.py"


rule allocation:
    message:
        "Tolerance allocation of scenario {wildcards.scenario} (threads: {threads})"
    input:
        scenario=rules.resolve_scenario.output[0],
    output:
        table=report(
            f"{RESULTS}/{{scenario}}/allocation.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Decisions",
        ),
        path=report(
            f"{RESULTS}/{{scenario}}/allocation_path.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Decisions",
        ),
        surrogate=report(
            f"{RESULTS}/{{scenario}}/allocation_surrogate.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Decisions",
        ),
    threads: config["threads"]["simulate"]
    # the longest job, and it needs only the scenario: started first, it does not end the run alone
    priority: 10
    log:
        f"{LOGS}/{{scenario}}/allocation.log",
    benchmark:
        f"{RESULTS}/{{scenario}}/benchmarks/allocation.tsv"
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/decide.py"
