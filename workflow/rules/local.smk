# One-at-a-time sweep of each error type over the magnitudes, five-point
# stencil (with the h/2 kink check) at each magnitude.


rule local:
    input:
        scenario=rules.resolve_scenario.output[0],
    output:
        report(
            f"{RESULTS}/{{scenario}}/local.parquet",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Tables",
        ),
    threads: config["threads"]["local"]
    resources:
        mem_mb=1000,
        runtime=60,
    message:
        "Local sensitivities of scenario {wildcards.scenario} (five-point stencils, threads: {threads})"
    log:
        f"{LOGS}/{{scenario}}/local.log",
    benchmark:
        f"{RESULTS}/{{scenario}}/benchmarks/local.tsv"
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/local.py"
