# OSQP: ADMM (sparse). To agree with the active-set solvers to ~1e-6 it needs tight eps_abs and
# eps_rel (its defaults, 1e-3, leave errors of ~1e-1 in x), polishing (re-solves the equality
# QP on the detected active set, exact when that set is right; "polish" before osqp 1.0) and
# more iterations than the default 4000 to reach 1e-8. A first step size rho = 0.01 (default
# 0.1) converges 2-5x faster on the cascade's levels (a 2-level iCub cascade, with bounds
# binding and without: docs/performance.md); where ADMM still stalls, the controller's
# fallback solver takes over. Still the slowest backend.
# raise_error: false reports a failure as "no solution" and silences osqp's warning that this
# default will change. OSQP prints "Polishing not needed" when no constraint is active.
_target_: bench.controller.qp.QpsolversSolver
name: osqp
eps_abs: 1.0e-8
eps_rel: 1.0e-8
polishing: true
max_iter: 20000
rho: 0.01
raise_error: false
