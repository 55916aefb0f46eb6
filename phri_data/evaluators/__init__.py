"""Evaluation of learners on recorded sessions (docs/metrics.md).

Public API (import from the modules; this package imports nothing heavy). The metric
definitions themselves are one layer down, in `phri_data.metrics`, because the recorder
computes them too:

* `phri_data.evaluators.evaluate.evaluate` — replay or closed-loop evaluation of a dataset
  into metrics.parquet, thetas.parquet, summary.parquet, report.md and plots/ (`phri evaluate`);
* `phri_data.evaluators.statistics` — describe (mean, SD, bootstrap CI, IQM), paired tests,
  repeated-measures ANOVA;
* `phri_data.evaluators.scientific_check.run_scientific_check` — map vs none against the
  CoRL 2017 results, in simulation;
* `replay`, `closed_loop`, `jobs` — per (session × learner) scoring; `plots`, `report`,
  `outputs`, `tables` — the output files.
"""
