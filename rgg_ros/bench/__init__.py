"""Benchmarks: latency and throughput measured side by side against a baseline in one run."""
