# Example robot plugin from outside the tree (examples/icub_variant_robot/icub_variant.py):
# iCubNancy01 as conf/robot/icub_nancy01.yaml (composed first), every effort limit doubled.
defaults:
  - icub_nancy01
  - _self_
_target_: icub_variant.stronger
effort_scale: 2.0
