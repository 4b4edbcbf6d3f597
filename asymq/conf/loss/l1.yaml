# L̂1 (paper Eq 8): SMSE without the stop-gradient on the softmax weights. The paper gives no
# temperature for it: with DDPG on the six MuJoCo envs conf/paper/ uses Table 2's DDPG+SMSE
# temperatures; elsewhere T below applies.
# clip: Eq 8 has none; asymq keeps SMSE's (logits -td/T clamped to ±ln(clip) before the softmax;
# null: no clip). Where it is active the softmax's gradient is zero (docs/reference.md,
# "Decisions where the paper is silent").
_target_: asymq.losses.L1
name: l1
T: 10
clip: 2
