# DAQP through qpsolvers.solve_qp, like every other backend (the same x as solver=daqp).
_target_: bench.controller.qp.QpsolversSolver
name: daqp
