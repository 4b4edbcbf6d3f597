# Mean squared TD error: the baseline (SMSE with T = ∞).
_target_: asymq.losses.MSE
name: mse
