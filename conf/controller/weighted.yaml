# Soft priorities only: one QP with every task weighted (what mink.solve_ik solves), on the same
# stack, tasks and limits as hqp.yaml. Level i's residuals are multiplied by level_weights[i].
defaults:
  - hqp
  - _self_
_target_: bench.controller.controller.WeightedController
level_weights: [100.0, 10.0, 1.0, 0.1]   # the feet, head + waist, hands + CoM, posture
