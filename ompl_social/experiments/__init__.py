"""Experiments: OMPL benchmarks, the paper's tables, throughput, group scoring, calibration."""
