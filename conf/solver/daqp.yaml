# DAQP: dual active-set, dense. Exact and the fastest here, also on the degenerate lower levels
# of a strict hierarchy; the default. Called directly (bench.controller.qp.DaqpSolver: the call
# qpsolvers makes, without its per-call conversions); `solver=daqp_qpsolvers` goes through
# qpsolvers instead, like every other backend.
# primal_tol: DAQP's default (1e-6) leaves a bound violated by up to that much, and a lower
# level can amplify it: at rall's first control step 7e-7 rad of violation moved the posture
# level's dq 2.4e-4 rad away from quadprog's, clarabel's, osqp's and proxqp's (which agree to
# 4e-10), and over a roll-out F moved by up to 1.7 % (s1). At 1e-9, the cascade's own
# feasibility tolerance, the gap there is 5e-11 and the 12 starts' F equal quadprog's to
# <= 0.011 (r1 excepted: quadprog fails there), at no measurable cost.
_target_: bench.controller.qp.DaqpSolver
primal_tol: 1.0e-9
