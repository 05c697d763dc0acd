"""`python -m bench.perf [options]` (what `make bench` runs): see `bench.perf.benchmark`."""

import sys

from bench.perf.benchmark import main

raise SystemExit(main(sys.argv[1:]))
