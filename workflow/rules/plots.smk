# Figures, one rule each (small jobs: grouped together on a cluster).


rule plot_local_ranking:
    input:
        local=rules.local.output[0],
    output:
        f"{RESULTS}/{{scenario}}/plots/local_ranking.png",
    log:
        f"{LOGS}/{{scenario}}/plots/local_ranking.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/plot.py"


rule plot_sensitivity_curves:
    input:
        local=rules.local.output[0],
    output:
        f"{RESULTS}/{{scenario}}/plots/sensitivity_curves.png",
    log:
        f"{LOGS}/{{scenario}}/plots/sensitivity_curves.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/plot.py"


rule plot_sobol_ranking:
    input:
        indices=rules.sobol.output.indices,
    output:
        f"{RESULTS}/{{scenario}}/plots/sobol_ranking.png",
    log:
        f"{LOGS}/{{scenario}}/plots/sobol_ranking.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/plot.py"


rule plot_te_distribution:
    input:
        scenario=rules.resolve_scenario.output[0],
        results=f"{RESULTS}/{{scenario}}/results_montecarlo.parquet",
    output:
        f"{RESULTS}/{{scenario}}/plots/te_distribution.png",
    log:
        f"{LOGS}/{{scenario}}/plots/te_distribution.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/plot.py"
