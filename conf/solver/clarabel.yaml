# Clarabel: interior point (sparse). Its x error in directions that only the cascade's small
# damping ε sees grows like sqrt(duality gap / ε): the defaults (1e-8) leave ~1e-2 there, 1e-11
# ~1e-4; gap and feasibility tolerances of 1e-12 give ~1e-6 on iCub-sized stacks. Tighter
# than this it often ends "AlmostSolved" (reported as no solution; the controller's fallback
# solver then takes over, as it does for the rare AlmostSolved at 1e-12: controller.fallback).
_target_: bench.controller.qp.QpsolversSolver
name: clarabel
tol_gap_abs: 1.0e-12
tol_gap_rel: 1.0e-12
tol_feas: 1.0e-12
tol_ktratio: 1.0e-10
