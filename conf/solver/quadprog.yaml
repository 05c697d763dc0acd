# quadprog: Goldfarb–Idnani dual active-set, dense. Exact when it succeeds; it may reject a
# lower level pinned by bounds active at a higher level (degenerate), where the controller's
# fallback solvers take over (controller.fallback: quadprog again, which fails alike, then
# DAQP; bench.controller.cascade).
_target_: bench.controller.qp.QpsolversSolver
name: quadprog
