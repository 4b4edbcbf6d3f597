# The published numbers the results page sets asymq's runs beside, each table with its source.
# Returns are in the envs' own units (the paper prints Table 1 in thousands, Swimmer in hundreds and
# HalfCheetah in ten-thousands; `scale` is the power of ten of its row). mean, std over the seeds.

paper_table1:
  source: >-
    AsymQ paper, Table 1: average return over 5 seeds, ± one standard deviation, MuJoCo -v3; the budget, 1M steps,
    is that of its Fig 5 learning curves (conf/env/_mujoco.yaml), not stated beside the table
  steps: 1000000
  # the paper's columns, in its order: (algo, loss)
  methods:
    - {label: DDPG, algo: ddpg, loss: mse}
    - {label: SAC-D, algo: sac_d, loss: mse}
    - {label: SAC-S, algo: sac_s, loss: mse}
    - {label: TD3, algo: td3, loss: mse}
    - {label: DDPG+SMSE, algo: ddpg, loss: smse}
    - {label: SAC-S+SMSE, algo: sac_s, loss: smse}
    - {label: DDPG+SMSE*, algo: ddpg, loss: smse_star}
    - {label: "DDPG+L̂1", algo: ddpg, loss: l1}
    - {label: "DDPG+L̂2", algo: ddpg, loss: l2}
  # rows, in the paper's order; one [mean, std] per method above
  envs:
    swimmer: {scale: 2, cells: [[147, 6], [76, 24], [130, 12], [65, 27], [143, 9], [133, 10], [116, 21], [121, 9], [146, 8]]}
    halfcheetah: {scale: 4, cells: [[11200, 300], [10900, 400], [10800, 1000], [9300, 1300], [10200, 500], [10100, 1000], [10300, 600], [10100, 1100], [10700, 500]]}
    walker2d: {scale: 3, cells: [[1670, 370], [4100, 480], [3070, 550], [3780, 330], [4150, 460], [4650, 180], [4160, 500], [3670, 250], [4260, 380]]}
    hopper: {scale: 3, cells: [[1870, 330], [3230, 260], [1830, 240], [3400, 410], [3590, 270], [3210, 160], [3240, 180], [3270, 230], [3340, 310]]}
    ant: {scale: 3, cells: [[1290, 490], [3830, 1110], [1120, 410], [5370, 480], [5660, 250], [5150, 1120], [5420, 320], [5240, 440], [4980, 380]]}
    humanoid: {scale: 3, cells: [[1740, 110], [5000, 370], [1370, 170], [5340, 210], [5160, 200], [4850, 280], [5160, 400], [4290, 430], [4950, 470]]}

paper_table4:
  source: >-
    AsymQ paper, Table 4: MinAtar, DQN and DQN+SMSE, mean ± std over 5 seeds; the paper says it used the MinAtar
    paper's hyperparameters and states no budget: 5M frames is the MinAtar paper's protocol
  steps: 5000000
  cells:
    - {env: minatar_breakout, algo: dqn, loss: mse, mean: 17.15, std: 0.94}
    - {env: minatar_breakout, algo: dqn, loss: smse, mean: 17.53, std: 2.28}

cleanrl:
  source: >-
    CleanRL's published returns on the v4 envs: "the average episodic returns ... (3 random seeds)", returns of
    training episodes (with exploration noise), not of a deterministic evaluation
  pages:
    ddpg: {url: "https://docs.cleanrl.dev/rl-algorithms/ddpg/#experiment-results", commit: 35896b1}
    td3: {url: "https://docs.cleanrl.dev/rl-algorithms/td3/#experiment-results", commit: 33a5609}
  cells:
    - {env: hopper, algo: ddpg, mean: 1576.78, std: 818.98}
    - {env: walker2d, algo: ddpg, mean: 1240.16, std: 390.10}
    - {env: hopper, algo: td3, mean: 3134.61, std: 360.18}
    - {env: walker2d, algo: td3, mean: 4057.59, std: 658.78}

cleanrl_sac_v2:
  source: >-
    CleanRL's SAC page gives -v2 returns only, of a SAC with two critics (asymq's sac_d, not the single-critic
    SAC-S): quoted under the table, not put beside SAC-S
  page: {url: "https://docs.cleanrl.dev/rl-algorithms/sac/", commit: 01bd173}
  cells:
    - {env_id: Hopper-v2, mean: 2685.76, std: 762.16}
    - {env_id: Walker2d-v2, mean: 4418.15, std: 592.82}
