"""On-demand performance benchmarks (``python -m benchmarks``); never run as timed tests."""
