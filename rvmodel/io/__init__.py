"""Files in and out: Parquet tables with enforced schemas and provenance
metadata, written atomically (``tables``, ``schemas``), the single run's
outputs (``outputs``) and the plots (``plotting``, ``plots``)."""
