# Example QP-solver plugin from outside the tree (examples/bounded_daqp_solver/bounded_daqp.py):
# DAQP with at most iter_limit iterations per QP; a QP it gives up on goes to controller.fallback.
_target_: bounded_daqp.BoundedDaqpSolver
iter_limit: 100
log_every: 500
primal_tol: 1.0e-9   # as conf/solver/daqp.yaml
