# L̂1 (paper Eq 8): SMSE without the stop-gradient on the softmax weights. The paper gives no
# temperature for it; T below is our default.
_target_: asymq.losses.L1
name: l1
T: 10
clip: 2
