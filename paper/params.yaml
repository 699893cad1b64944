# The paper's study (paper/dvc.yaml, `dvc repro -P`): the adversarial baselines GAIL, GAIfO and
# FEM (`bco imitate`) beside the tool's BCO(0), BC and BCO(alpha), and the report. The study
# reads the tool's pipeline outputs and params.yaml (demos, evaluation protocol, the experts'
# TRPO blocks, which are the generators here); these are only its own settings. As in
# params.yaml, `defaults:` is what every domain shares; run `bco generate-dvc` after adding or
# removing a key of a domain.

adversarial:
  defaults:
    timesteps: 300000          # reduced budget (post-demo interactions); full: 10x
    eval_every: 10000          # learning-curve point (Figure 3) every N generator steps
    eval_episodes: 10          # per curve point, counted apart as evaluation interactions
    disc_hidden: 100,100       # GAIL / GAIfO discriminator (tanh), as in Ho and Ermon 2016
    disc_lr: 0.0003
    disc_epochs: 1             # discriminator passes over each rollout
    fem_decay: 0.9             # FEM: running mean of the policy's feature expectations
    reward_sign: positive      # falling ends the episode: reward surviving
    reward_features: all       # observation indices the reward model sees
    seed: 0
  domains:
    cartpole:
      timesteps: 100000        # full: 1000000
      eval_every: 5000
    mountaincar:
      reward_sign: negative    # reaching the flag ends the episode: reward ending
    reacher:
      eval_every: 20000
      eval_episodes: 20
      # fixed 50-step episodes: the reward's sign does not matter
    ant:
      timesteps: 500000        # full: 5000000
      eval_every: 25000
      eval_episodes: 5

# `bco sweep` (Ray): every listed demo count of each method at seeds 0..seeds-1; bco_alpha runs
# every alpha of params.yaml's bco_alpha.alphas. Seed 0 is the pipeline's own run. Finished
# cells are kept in data/sweeps/cells/, so a rerun runs only new or changed cells. A domain in
# `domain_seeds` runs that many seeds instead, one in `domain_alphas` only those alphas (Ant:
# each cell takes minutes here; the tool's own alpha; Acrobot, added to the tool's domains
# after the paper's four: the tool's own alpha).
sweep:
  seeds: 20
  domain_seeds:
    ant: 5
  domain_alphas:
    ant: [0.004]
    acrobot: [0.004]
  domains:
    cartpole:
      bco0: [1, 5, 10]
      bc: [1, 5, 10]
      bco_alpha: [10]
    mountaincar:
      bco0: [1, 4, 7, 10]
      bc: [1, 4, 7, 10]
      bco_alpha: [10]
    reacher:
      bco0: [1, 5, 10, 15]
      bc: [1, 5, 10, 15]
    ant:
      bco0: [10]
      bc: [10]
      bco_alpha: [10]
    acrobot:
      bco0: [10]
      bc: [10]
      bco_alpha: [10]
