# L̂2 (paper Eq 8/16): T^(-sign δ)·δ², averaged over the batch (the paper writes a sum).
_target_: asymq.losses.L2
name: l2
T: 1.5                    # paper B.4: 1.5 works for all environments (grid {1.2, 1.5, 2.0})
