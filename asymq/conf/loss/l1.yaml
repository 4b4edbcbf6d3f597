# L̂1 (paper Eq 8): SMSE without the stop-gradient on the softmax weights. The paper gives no
# temperature for it: with DDPG on the six MuJoCo envs conf/paper/ uses Table 2's DDPG+SMSE
# temperatures; elsewhere T below applies.
_target_: asymq.losses.L1
name: l1
T: 10
clip: 2
