"""`make bench`: what a roll-out costs, measured from outside the library.

- `bench.perf.profile`: `StageTimer`, which times a roll-out's stages by wrapping the methods
  that do them (the library measures nothing itself, so profiling off costs nothing);
- `bench.perf.__main__` (``python -m bench.perf``): the benchmark itself, writing
  outputs/bench/perf.json.

Nothing in the library imports this package.
"""
