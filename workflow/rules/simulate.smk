# Scatter-gather of the model runs: one job per chunk of design rows, each
# chunk its own Parquet file written atomically, so an interrupted run keeps
# its finished chunks and a rerun computes only the missing ones.


rule simulate_chunk:
    """Rows [chunk * chunk_size, (chunk + 1) * chunk_size) of a design, with
    joblib n_jobs = threads."""
    input:
        scenario=rules.resolve_scenario.output[0],
        design=rules.sample.output[0],
    output:
        f"{RESULTS}/{{scenario}}/chunks/{{kind}}/chunk_{{chunk}}.parquet",
    params:
        chunk_size=CHUNK_SIZE,
    threads: config["threads"]["simulate"]
    resources:
        mem_mb=1000,
        runtime=30,
    message:
        "Simulating {wildcards.kind} chunk {wildcards.chunk} of scenario {wildcards.scenario} ({params.chunk_size} runs, threads: {threads})"
    log:
        f"{LOGS}/{{scenario}}/simulate_{{kind}}/chunk_{{chunk}}.log",
    benchmark:
        f"{RESULTS}/{{scenario}}/benchmarks/simulate_{{kind}}/chunk_{{chunk}}.tsv"
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/simulate_chunk.py"


rule gather:
    """All chunks of a design, in design order, checked against the design."""
    input:
        scenario=rules.resolve_scenario.output[0],
        design=rules.sample.output[0],
        chunks=chunk_files,
    output:
        f"{RESULTS}/{{scenario}}/results_{{kind}}.parquet",
    message:
        "Gathering the {wildcards.kind} chunks of scenario {wildcards.scenario}"
    log:
        f"{LOGS}/{{scenario}}/gather_{{kind}}.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/gather.py"
