# The source study under each of its open readings (cam phase table, dead-zone
# shape, Palmgren reading): its local sensitivities side by side with the
# values the source states (rvmodel.study.readings).


rule source_readings:
    input:
        scenario=rules.resolve_scenario.output[0],
    output:
        table=f"{RESULTS}/{{scenario}}/readings.parquet",
        closest=f"{RESULTS}/{{scenario}}/readings_closest.parquet",
        page=f"{RESULTS}/{{scenario}}/readings.md",
    threads: config["threads"]["local"]
    resources:
        mem_mb=1000,
        runtime=30,
    log:
        f"{LOGS}/{{scenario}}/readings.log",
    message:
        "{wildcards.scenario}: the local study under each of the source's open readings"
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/readings.py"
