# Bare S1 of Eq. 4 as the paper writes it, the feet in one level with the head and the waist (which
# trades sole pose for waist height, see hqp.yaml), and no task below it: the spare degrees of
# freedom follow the QP's damping.
defaults:
  - hqp
  - _self_
stack: (l_foot + r_foot + head + waist) / (l_hand + r_hand + com)
