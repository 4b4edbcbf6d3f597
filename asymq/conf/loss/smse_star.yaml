# SMSE* (Algorithm 1): SMSE with T tuned from the effective batch ratio (EBR, Eq 7).
_target_: asymq.losses.SMSEStar
name: smse_star
T: 10                     # initial temperature
clip: 2
ebr_low: 0.95             # paper B.3: desired EBR band (0.95, 0.98)
ebr_high: 0.98
multiplier: 1.01          # not given in the paper (Fig 9: results are robust to it); our choice
every: ${algo.policy_frequency}  # critic updates between T adjustments (the paper's d; not given)
