# make table2 / python -m bench.table2 [overrides]: the paper's benchmark grid (Sec. IV-B).
#
# Every top-level key of this file is a *grid-level* key: an override whose key starts with one
# of them (grid.*, parallel.*, out, quick, store.*, figures.*, report.*) configures the grid.
# Every other override is *run-level* (controller=weighted, task.max_tilt=0.4, ...) and is
# applied to every run of the grid, after the run's own init/optimizer/seed/budget.

grid:
  inits: [r1, r2, r3, r4, rall, s1, s2, s3, s4, s5, sall, all]   # Table I
  optimizers: [ags, cobyla, ccmaes]                             # conf/optimizer/<name>.yaml
  seeds: 30                  # runs per stochastic optimizer: seeds 0 .. seeds-1 (the paper's 30)
  stochastic: [ccmaes, cmaes]   # optimizers run once per seed; the others run once
  deterministic_seed: 0      # the seed of the deterministic optimizers' single run
  budgets:                   # K per optimizer; null = optimizer.budget of conf/optimizer/<name>.yaml
    none: null               #   (cobyla 500, ags 2000, ccmaes 500, cmaes 500: the paper's K)
    cobyla: null
    ags: null
    ccmaes: null
    cmaes: null
  perturb_starts: 0          # N > 0: each deterministic optimizer runs from N starts x0 + eps instead of its one x0 (docs/table2.md)
                             #   eps = 1e-6 (upper - lower) z, z ~ N(0, 1) seeded by the start's index p = 0..N-1 (task.x0_perturbation)

parallel:
  backend: loky              # where runs execute: loky (this machine) | dask | submitit (Slurm) | ray | sequential (in the grid process, debugging); docs/distributed.md
  n_jobs: -1                 # runs at a time on this machine (loky workers, the Dask LocalCluster's workers, local submitit jobs, local Ray CPUs); -1 = every core
  address: null              # dask: tcp://host:port of a running scheduler; ray: a cluster's address or auto (null: start a local one of n_jobs workers)
  cluster: slurm             # submitit: slurm | local (the same jobs on this machine, without Slurm)
  run_timeout_s: null        # a run's process still running after this many seconds is killed, the run failed (null: no limit; not with sequential)
  progress_every: 10         # a run notes its roll-out count for the progress bar every N roll-outs
  refresh_s: 2.0             # seconds between two refreshes of the grid's progress bar
  exit_with_parent: false    # Linux: die with the launching process (make sets it: kill -9 of make ends the grid)
  numba_cache_dir: auto      # NUMBA_CACHE_DIR of the runs: auto = numba's default (beside the sources) on a local disk, a node-local <tmp>/bench-numba-<uid> when the checkout is on a network filesystem; null = numba's default; or a folder
  stale_s: 300               # a lock or a staging folder whose owner is on another machine is abandoned after this long without a heartbeat
  slurm:                     # submitit's jobs (one per run, a job array on Slurm)
    folder: null             # job files and logs (null: <out>/submitit); on Slurm a shared folder
    partition: null          # Slurm partition (null: the cluster's default)
    timeout_min: 60          # a job's time limit (raised to run_timeout_s + 2 min when that is longer)
    array_parallelism: 64    # jobs of the array running at once
    cpus_per_task: 1
    mem_gb: 4
    poll_s: null             # seconds between two looks at the jobs (null: 0.5 local, 10 on Slurm)
    additional: {}           # any other sbatch option, e.g. {account: myproj, qos: normal}

out: outputs/table2          # results folder; finished runs are cached in out/runs/<key>/
reference: docs/results/table2   # earlier results (runs.csv, runs/<key>/) reported beside this grid's on its sets; null: none
                             #   (comparison.csv, comparison_tests.csv, Figs. 10-11; relative to the project). A folder you name is
                             #   refused if its runs had another task; this default is then skipped with a note (docs/table2.md)
reference_ignore: []         # run-config keys the task check skips (e.g. [controller.hierarchy] for a reference made before the key existed)

dry_run: false               # true: plan the grid, print what is cached and what would run, run nothing
quick: false                 # true (make table2 QUICK=1): apply quick_overrides before the command line's
quick_overrides:             # a first look: ags 200, cobyla 100, ccmaes 100 x 5 seeds
  - grid.seeds=5
  - grid.budgets.ags=200
  - grid.budgets.cobyla=100
  - grid.budgets.ccmaes=100

store:
  code_version: auto         # auto = a hash, by rule, of what a run executes and reads (docs/table2.md, "Keys"); any other string pins it (at your own risk)
  code_entry: bench.table2.worker   # the run executor: it and every project module it imports (transitively, found statically), with every module a config's _target_ names ...
  code_roots: [plugins, bench/data]  # ... every file under these folders (relative to the project; any plugin may be a target; the data runs read), and every config but this file
  packages: [numpy, scipy, mujoco, icub-models, mink, qpsolvers, daqp, quadprog, proxsuite, clarabel, osqp, nlopt, cma]

table:
  quantiles: [0.25, 0.5, 0.75]   # q1, median, q3: Table II's "median (IQR)" and the figures' bands
  decimals: 2
  names: {none: none, cobyla: COBYLA, ags: AGS, ccmaes: CCMA-ES, cmaes: CMA-ES (pycma)}

figures:
  dpi: 150
  convergence_init: r2       # Fig. 5: best F against roll-outs on this set
  trajectory_init: all       # Figs. 8-9: initial vs optimized on this set
  trajectory_optimizers: [cobyla, ccmaes]   # Fig. 8 and 9 show these (the paper leaves AGS out)
  references: [waist_z, com_x]              # Fig. 8 panels (trajectory columns <name>_ref)
  torque_joints:             # Fig. 9 panels: the v = 5 joints of Eq. 13, by group
    hips: [l_hip_pitch, r_hip_pitch]
    torso: [torso_pitch, torso_roll]
    shoulders: [l_shoulder_pitch, r_shoulder_pitch]

report:
  paper: bench/table2/paper.yaml            # the paper's Table II, relative to the project
  previous:                                 # an earlier grid's runs.csv to compare with (null: none)
    runs: docs/results/table2_v1/runs.csv   # relative to the project
    label: v1                               # its name in the report ...
    label_now: v2                           # ... and this grid's
    changes:                                # what changed between them (report.md's section)
      - "the robot's start corresponds to the demonstrations' first frame: arms hanging, hips abducted 0.1 rad (the firmware's hip-roll range starts at 0)"
      - "one box for human and robot: the human's hand target is the robot's grasp target (0.20, 0.25) m mapped through the inverse of Eq. 10; the squat's depth and the stoop's trunk flexion are solved from reaching it"
      - "iCubNancy01's firmware joint ranges (torso pitch 70 deg instead of 84, knee 90 instead of 125, ankle pitch +-30, hip roll [0, 80], ...)"
      - "joint limits kept off the stops by each joint's static servo sag under load, on top of the 0.05 rad margin"
      - "the 1 kg box on the distal forearms instead of the palms; the wrists held by the controller"
      - "Eq. 13 charges a joint stop's torque with its sign (+ at a lower stop, - at an upper one)"
