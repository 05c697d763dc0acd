# Example robot variant that needs no code: iCubNancy01 as conf/robot/icub_nancy01.yaml
# (composed first) with the URDF's joint ranges instead of the firmware's.
defaults:
  - icub_nancy01
  - _self_
joint_limits: urdf
