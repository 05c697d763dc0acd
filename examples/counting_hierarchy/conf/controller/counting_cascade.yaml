# Example hierarchy solver from outside the tree (examples/counting_hierarchy/counting_cascade.py):
# the default controller (conf/controller/hqp.yaml, composed first) with controller.hierarchy a
# config with _target_ instead of a name (cascade, daqp). The controller passes n and
# regularization; the QP backend and the fallback are this config's own: here the run's solver=
# and the controller's fallback, so the result is the default's.
defaults:
  - hqp
  - _self_
hierarchy:
  _target_: counting_cascade.CountingCascade
  solver: ${solver}
  fallback: ${controller.fallback}
  log_every: 500
