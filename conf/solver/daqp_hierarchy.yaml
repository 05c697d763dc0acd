# @package _global_
# Kept as an alias of what it now means: DAQP's native hierarchical solver is not a QP backend
# of the cascade but another algorithm for the strict hierarchy, chosen by controller.hierarchy.
# This choice is controller.hierarchy=daqp (primal_tol 1e-6, DAQP's default) with solver=daqp
# for everything else. It is NOT equivalent to the default cascade: a level in conflict with the
# levels above is solved to its undamped optimum (the cascade's eps -> 0 limit), and the lift
# passes near singular configurations where that matters (docs/controller.md).
alias: solver=daqp_hierarchy is controller.hierarchy=daqp (DAQP's native hierarchy) with solver=daqp
controller:
  hierarchy: daqp
  hierarchy_options: {primal_tol: 1.0e-06}
solver:
  _target_: bench.controller.qp.DaqpSolver
  primal_tol: 1.0e-9
