# Measured units (docs/measured.md): the TE of every unit of a measured data
# set's assembly table, one row per unit, and the selective assembly of its
# lots.  On when config has a `measured:` section (config/config.yaml runs the
# example data set, examples/measured/, in seconds).

if MEASURED:
    MEASURED_DIR = _measured_setup()
    MEASURED_TABLES = sorted(str(p) for p in MEASURED_DIR.iterdir() if p.suffix in (".csv", ".parquet"))

    rule measured_units:
        """TE metrics of every unit of the assembly table (rvmodel.io.measured.units_table)."""
        input:
            MEASURED_TABLES,
        output:
            f"{RESULTS}/measured/units.parquet",
        params:
            measured=MEASURED,
        threads: config["threads"]["simulate"]
        log:
            f"{LOGS}/measured/units.log",
        message:
            f"Simulating every unit of the measured data set {MEASURED['dir']}"
        conda:
            "../envs/rvmodel.yaml"
        script:
            "../scripts/measured.py"

    rule measured_assemble:
        """Selective assembly of the data set's lots against random assembly
        (rvmodel.study.selective)."""
        input:
            MEASURED_TABLES,
        output:
            assembly=f"{RESULTS}/measured/assemble/assembly.csv",
            units=f"{RESULTS}/measured/assemble/selective_units.parquet",
            comparison=f"{RESULTS}/measured/assemble/assembly_comparison.parquet",
            plot=f"{RESULTS}/measured/assemble/assembly_comparison.png",
        params:
            measured=MEASURED,
        log:
            f"{LOGS}/measured/assemble.log",
        message:
            f"Selective assembly of the measured lots of {MEASURED['dir']}, against random assembly"
        conda:
            "../envs/rvmodel.yaml"
        script:
            "../scripts/measured.py"
