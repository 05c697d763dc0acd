"""`python -m bench.table2 [overrides]` (what `make table2` runs): plan the grid, do the runs
not yet in the cache, then write runs.csv, Table II, Figs. 5–9 and report.md in ``out``.

    python -m bench.table2                                   # the paper's grid
    python -m bench.table2 quick=true                        # reduced budgets (make table2 QUICK=1)
    python -m bench.table2 'grid.inits=[r1,all]' grid.optimizers=[cobyla] controller=weighted

Bad input ends with one line on stderr and exit status 2; a grid with failed runs (kept with their
reason, retried by the next launch) or interrupted by a dead worker
ends with status 1, by Ctrl-C or SIGTERM with status 130 (run the same command again to resume).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from omegaconf.errors import OmegaConfBaseException

from bench import numerics
from bench.errors import BenchError
from bench.table2.settings import PROJECT_DIR, Settings, load_settings

if TYPE_CHECKING:  # annotations only: the pipeline imports its modules where it runs them
    import pandas as pd

    from bench.table2.reference import Reference
    from bench.table2.store import RunStore

EXIT_INPUT, EXIT_GRID, EXIT_INTERRUPTED = 2, 1, 130


def run(settings: Settings) -> dict:
    """The whole pipeline for composed settings; returns what was written."""
    from bench.table2.aggregate import runs_frame
    from bench.table2.grid import plan
    from bench.table2.reference import for_grid
    from bench.table2.runner import exit_with_parent, run_grid
    from bench.table2.store import RunStore
    from bench.table2.version import code_version, git_state, package_versions

    cfg = settings.grid
    if bool(cfg.parallel.get("exit_with_parent", False)):
        exit_with_parent()
    out = settings.out
    t0 = time.perf_counter()
    code = code_version(PROJECT_DIR, cfg.store)
    specs = plan(cfg, settings.run_overrides, code)
    store = RunStore(out / "runs")
    reference, ref_notes = for_grid(cfg, specs, PROJECT_DIR, out)  # a reference with another task fails here
    for note in ref_notes:
        print(f"table2: note: {note}", file=sys.stderr)
    if bool(cfg.dry_run):
        return dry_run(specs, store)
    git, packages = git_state(PROJECT_DIR), package_versions(cfg.store.packages)
    environment = {"code_version": code, "git": git, "python": sys.version.split()[0], "packages": packages,
                   "kernels": numerics.state()}
    rows = run_grid(specs, store, cfg.parallel, out, environment)
    df = runs_frame(rows, {s.key: s.perturbation for s in specs})
    return write_outputs(settings, df, store, code, reference, packages, git, t0)


def write_outputs(settings: Settings, df: pd.DataFrame, store: RunStore, code: str, reference: Reference | None = None,
                  packages: dict | None = None, git: dict | None = None, t0: float | None = None) -> dict:
    """Everything a grid writes from its runs frame `df` (whatever failed, even no row at all):
    runs.csv, the tables, parquets, comparison, figures, report.md; returns what was written.
    `reference`, `packages` and `git` make report.md's version warning; `t0` times the summary."""
    from bench.table2.aggregate import Histories, compare, write_comparison, write_parquets, write_tables
    from bench.table2.figures import comparison_figures, make_figures
    from bench.table2.reference import version_warning
    from bench.table2.report import write_report

    cfg, out = settings.grid, settings.out
    t0 = time.perf_counter() if t0 is None else t0
    inits = [str(i) for i in cfg.grid.inits]
    optimizers = [str(o) for o in cfg.grid.optimizers]
    table = write_tables(df, out, inits, optimizers, cfg.table)
    histories = Histories(store, reference)
    write_parquets(df, out, histories)  # runs.parquet, history.parquet
    comparison = compare(df, code, histories, inits, reference)  # this grid beside the reference, per set
    write_comparison(comparison, out)
    figures = make_figures(df, store, out, inits, optimizers, cfg.figures, cfg.table)
    across = comparison_figures(comparison, out, cfg.figures, cfg.table)  # Figs. 10-11
    figures.written += across.written
    figures.notes += across.notes
    warning = version_warning(reference, code, packages or {}, git) if reference else None
    write_report(out, df, table, store, cfg, figures.notes, PROJECT_DIR, comparison=comparison, warning=warning)
    if warning:
        print(f"table2: note: {warning.replace('**', '').lstrip('> ')}", file=sys.stderr)
    for note in figures.notes:
        print(f"table2: note: {note}", file=sys.stderr)
    print((out / "table2.md").read_text())
    n_failed = int((df["status"] == "failed").sum())
    print(f"table2: {len(df)} runs ({n_failed} failed) in {time.perf_counter() - t0:.0f} s; wrote "
          f"{out / 'runs.csv'}, runs.parquet, history.parquet, table2.csv, table2.md, comparison.csv, "
          f"comparison_tests.csv, comparison_ranking.csv, {', '.join(figures.written)}, report.md", file=sys.stderr)
    return {"runs": df, "table": table, "figures": figures, "comparison": comparison, "failed": n_failed}


def dry_run(specs, store) -> dict:
    """Print the grid's size, what is cached and the roll-outs left (at most); run nothing."""
    from collections import Counter

    todo = [s for s in specs if not store.is_complete(s.key)]
    per = Counter((s.optimizer, s.budget) for s in specs)
    print(f"table2 (dry run): {len(specs)} runs, {len(specs) - len(todo)} cached in {store.root}, {len(todo)} to do, "
          f"at most {sum(s.max_rollouts for s in todo)} roll-outs; "
          + ", ".join(f"{o} K={b}: {n} runs" for (o, b), n in per.items()))
    return {"specs": specs, "todo": todo}


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point; the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--help" in argv or "-h" in argv:
        from bench.errors import print_text
        from bench.table2.settings import usage

        print_text(usage())
        return 0
    from bench.table2.runner import GridInterrupted
    from bench.table2.worker import handle_stop_signals

    # SIGTERM (kill, a scheduler's stop) ends the grid as Ctrl-C does: the runs in flight are
    # dropped, finished ones kept, and the session's end line written.
    handle_stop_signals()

    try:
        settings = load_settings(argv)
        written = run(settings)
        from bench.table2.html import after_grid  # the web page and its videos (docs/rendering.md)
        after_grid(settings)  # a failure there is a note: it never fails the grid
    except BenchError as err:
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        print(f"error: {msg}", file=sys.stderr)
        return EXIT_GRID if isinstance(err, GridInterrupted) else EXIT_INPUT
    except OmegaConfBaseException as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("\ntable2: interrupted; finished runs are kept: run the same command again to do the rest",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    # a failed run is kept with its reason and retried by the next launch; the status says so
    return EXIT_GRID if written.get("failed") else 0


if __name__ == "__main__":
    raise SystemExit(main())
