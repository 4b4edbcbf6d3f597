# REDQ (Chen et al. 2021, watchernyu/REDQ defaults): SAC with N critics, the target the min over a
# random subset of M of the N target critics (one subset per update and member, shared by the
# batch), G critic updates per env step, the policy (mean of all N critics) and α once per env step.
defaults:
  - sac_s
  - _self_
name: redq
num_critics: 10           # N
target: min_subset
num_min: 2                # M
actor_q: mean
utd: 20                   # G: critic updates per env step
policy_frequency: 1       # policy and α once per env step, after the G critic updates
learning_starts: 5000     # REDQ's start_steps; the paper's 25,000 is for its MuJoCo baselines
target_entropy: ${oc.select:env.mbpo_target_entropy,auto}  # REDQ/MBPO table where the env has one, else -act_dim
