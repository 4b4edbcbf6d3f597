# Softmax MSE (paper Eq 5, Fig 7). Table 2's temperatures for DDPG and SAC-S come from
# conf/paper/ when you do not set loss.T; elsewhere T below applies.
_target_: asymq.losses.SMSE
name: smse
T: 10                     # temperature; negative T weights under-estimated samples more; 0 is invalid
clip: 2                   # logits clipped to ±ln(clip): weights differ at most clip² (B.3); null: no clip
