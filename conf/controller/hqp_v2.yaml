# v2's stack (Table II v2, docs/results/table2_v2): S1's first level as the paper writes it, the
# feet in one sum with the head and the waist, the hands' X, Y and Z held (Y at its start), and
# no projection of the contacts. For the ablation (docs/results/ablation_v3.md) and comparisons.
defaults:
  - hqp
  - _self_
stack: (l_foot + r_foot + head + waist) / (l_hand + r_hand + com) / posture
contacts: null
tasks:
  l_hand: {axes: [x, y, z]}
  r_hand: {axes: [x, y, z]}
