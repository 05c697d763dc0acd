# DAQP: dual active-set, dense. Exact and the fastest here, also on the degenerate lower levels
# of a strict hierarchy; the default. Called directly (bench.controller.qp.DaqpSolver: the call
# qpsolvers makes, without its per-call conversions); `solver=daqp_qpsolvers` goes through
# qpsolvers instead, like every other backend.
_target_: bench.controller.qp.DaqpSolver
