"""The harness: plan a sweep's runs, execute them in supervised workers or on Dask, store them, name their code."""
