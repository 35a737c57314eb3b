"""Experiments: cases, Monte Carlo draws, the runner, executors and the result store."""
