# Example controller plugin from outside the tree (examples/damped_weighted_controller/
# damped_weighted.py): the weighted controller (conf/controller/weighted.yaml, composed first,
# itself the default stack and tasks) with extra damping on the torso's joints.
defaults:
  - weighted
  - _self_
_target_: damped_weighted.DampedWeightedController
joint_damping:
  'torso_.*': 1.0e-2
