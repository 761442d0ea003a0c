"""Studies: tune any experiment's config keys with NSGA-II, GA or CMA-ES, in parallel.

A study file (:mod:`locomotor.optimize.study`) names an experiment, the config keys to
vary, the metrics to optimise and the algorithm; :func:`~locomotor.optimize.engine.run_study`
runs it on local processes or a Dask cluster (:mod:`locomotor.optimize.backends`), storing
every evaluation in SQLite (:mod:`locomotor.optimize.store`) as it ends, so that a stopped
study resumes where it was.
"""
