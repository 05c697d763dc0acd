# Example cost plugin from outside the tree (examples/half_effort_cost/half_effort.py): Eq. 13
# with the default weights (conf/cost/effort.yaml, composed first), times `scale`.
defaults:
  - effort
  - _self_
_target_: half_effort.HalfEffort
scale: 0.5
