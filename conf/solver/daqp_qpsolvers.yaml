# DAQP through qpsolvers.solve_qp, like every other backend (the same x as solver=daqp).
_target_: bench.controller.qp.QpsolversSolver
name: daqp
primal_tol: 1.0e-9   # as in solver=daqp (see there)
