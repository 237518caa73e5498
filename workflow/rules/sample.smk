# The resolved scenario (scenario file + scenario_overrides) and the designs.


rule resolve_scenario:
    """Write the scenario as the workflow uses it; every later rule reads this
    file, and a change of the scenario (params) reruns everything downstream."""
    output:
        f"{RESULTS}/{{scenario}}/scenario.yaml",
    params:
        scenario=scenario_dict,
    message:
        "Resolving scenario {wildcards.scenario} (scenario file + scenario_overrides)"
    log:
        f"{LOGS}/{{scenario}}/resolve_scenario.log",
    localrule: True
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/resolve_scenario.py"


rule sample:
    """Design of error sets (Sobol' / Saltelli or Monte Carlo), one row per model run."""
    input:
        scenario=rules.resolve_scenario.output[0],
    output:
        f"{RESULTS}/{{scenario}}/design_{{kind}}.parquet",
    message:
        "Sampling the {wildcards.kind} design of scenario {wildcards.scenario}"
    log:
        f"{LOGS}/{{scenario}}/sample_{{kind}}.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/sample.py"
