# Example tasks from outside the tree: the default stack (conf/controller/hqp.yaml, composed
# first) with a third level holding both palms' orientation, above the postural level.
#   r_palm: declared from a built-in kind (a FrameTask holding the orientation only): no code;
#   l_palm: a PythonTask of your own (examples/hand_orientation_task/hand_orientation.py).
defaults:
  - hqp
  - _self_
stack: (l_foot + r_foot + head + waist) / (l_hand + r_hand + com) / (l_palm + r_palm) / posture
tasks:
  r_palm: {_target_: bench.controller.tasks.FrameTask, frame: r_hand, position_cost: 0.0, orientation_cost: 1.0}
  l_palm: {_target_: hand_orientation.HandOrientationTask, frame: l_hand, cost: 1.0}
