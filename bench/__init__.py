"""Benchmarks: `make bench` runs them all and writes results/bench.json."""
