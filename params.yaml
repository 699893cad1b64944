# Every number the tool's pipeline (dvc.yaml) uses. `defaults:` holds what every domain shares;
# a domain's own block overrides it key by key. A new environment is a new entry under
# `domains:`. After adding or removing a key of a domain, run `bco generate-dvc`: it rewrites
# dvc.yaml (and paper/dvc.yaml) so that every stage reads each value from where it is written
# (the `check-params` stage refuses a dvc.yaml that is out of date). The paper's study
# (GAIL, GAIfO, FEM, the report) has its own settings in paper/params.yaml.

defaults:
  expert:
    seed: 0
  demos:
    used: 10                   # BCO(0) and BC use the first `used` trajectories
    seed: 100
  explore:
    seed: 0
    action_repeat: 1           # each random action held this many steps (1: the paper's)
    noise_exponent: 0          # colored noise 1/f^beta: 0 uniform white (the paper's), 1 pink
    min_amplitude: 1           # continuous: each episode's scale from U(min, 1); 1: the paper's
    strategy: auto             # auto: chosen by how near it comes to the demos; fixed: the three above
    probe_share: 0.5           # auto: probes of probe_share x steps more, over the candidates
    probe_episodes: 10         # auto: at most this many episodes in each candidate's probe
  inverse_model:
    agent_features: all        # observation indices the inverse model sees
    hidden: 100,100            # paper: 2 x 100 LeakyReLU (MuJoCo)
    form: direct               # direct: M(a | s, s') (the paper's); forward: p(s' | s, a), by Bayes
    prior: uniform             # discrete: labels' action prior; demos: fitted to the demos (EM)
    activation: leaky_relu
    lr: 0.001
    batch_size: 64
    max_epochs: 1000
    patience: 30
    val_fraction: 0.3
    seed: 0
    std_head: fixed            # continuous actions: fixed (the paper's) or input (per-input std)
  policy:
    hidden: 32,32              # paper: 2 x 32 LeakyReLU, on the full state (MuJoCo)
    activation: leaky_relu
    lr: 0.001
    batch_size: 64
    max_epochs: 1000
    patience: 30
    val_fraction: 0.3
    seed: 0
    weighting: none            # BCO(0)'s cloning: none (the paper's), confidence, or drop
    drop_fraction: 0.1         # the most uncertain share that `weighting: drop` leaves out
  evaluate:
    episodes: 100              # the paper used 5000
    seed: 1000000
  bco_alpha:                   # `bco bco-alpha`: the tool's run (dvc.yaml) and Table 1's grid
    alpha: 0.004               # the tool's run, with demos.used demos
    demo_counts: [10]          # Table 1 (paper/dvc.yaml): every alpha below x these demo counts
    max_iterations: 30
    patience: 15               # iterations without a better judged score
    eval_episodes: 20          # judging episodes per iteration (counted in total_interactions)
    judge: shared              # shared: the same start states every iteration; fresh: new ones
    refit_max_epochs: 100      # IDM and policy refits continue from the last weights
    refit_patience: 5
    refit_samples: 0           # IDM refit samples per epoch, a fresh draw each (0: all)
    seed: 0

domains:
  cartpole:
    env_id: CartPole-v1
    expert:                      # `bco expert train cartpole`; not part of `dvc repro`
      hyperparams:               # rl-zoo3 hyperparams/trpo.yml, CartPole-v1, passed explicitly
        policy: MlpPolicy
        n_envs: 2
        n_timesteps: 100000
        n_steps: 512
        batch_size: 512
        cg_damping: 0.001
        gae_lambda: 0.98
        gamma: 0.99
        learning_rate: 0.001
        n_critic_updates: 20
    demos:
      episodes: 10             # recorded; the largest demo count
      max_transitions: 500     # per trajectory; a CartPole episode is at most 500 steps
    explore:
      steps: 1000              # |I_pre| (paper: 1000)
    inverse_model:
      hidden: linear           # paper: linear models for CartPole
      lr: 0.01
      max_epochs: 500
      patience: 20
    policy:
      hidden: linear
      lr: 0.04                 # 4 x the batch at 4 x the rate: batch 64 at 0.01's validation loss
      batch_size: 256          # in a quarter of the steps (reports/exploration/policy256)
      max_epochs: 500
      patience: 20

  mountaincar:
    env_id: MountainCar-v0
    expert:
      hyperparams:               # rl-zoo3 hyperparams/trpo.yml, MountainCar-v0
        policy: MlpPolicy
        normalize: true
        n_envs: 2
        n_timesteps: 100000
        n_steps: 1024
        n_critic_updates: 20
    demos:
      episodes: 10
      max_transitions: 200
    explore:
      steps: 2000              # paper: 2000
    inverse_model:
      hidden: 8,8              # paper: 2 hidden layers of 8 LeakyReLU units
      lr: 0.01
    policy:
      hidden: 8,8
      lr: 0.01
      weighting: confidence    # 20 seeds: 0.914 +/- 0.007 against the paper's 0.908 +/- 0.008
    bco_alpha:
      demo_counts: [1, 4, 7, 10]
      max_iterations: 60

  reacher:
    env_id: Reacher-v5
    expert:
      hyperparams:               # rl-zoo3 hyperparams/trpo.yml, ReacherBulletEnv-v0 (no Reacher v4/v5 entry)
        policy: MlpPolicy
        normalize: true
        n_envs: 2
        n_timesteps: 300000
        batch_size: 128
        n_steps: 1024
        gamma: 0.99
        gae_lambda: 0.95
        sub_sampling_factor: 1
        cg_max_steps: 25
        cg_damping: 0.1
        n_critic_updates: 20
        learning_rate: 0.001
        policy_kwargs:
          log_std_init: -1
          ortho_init: false
          activation_fn: relu
          net_arch: {pi: [256, 256], vf: [256, 256]}
    demos:
      episodes: 15
      max_transitions: 50      # a Reacher episode is 50 steps; the paper's Figure 5 used 50
    explore:
      steps: 5000              # paper: 5000
    inverse_model:
      # Reacher-v5 observation: 0-1 cos(joint), 2-3 sin(joint), 4-5 target position,
      # 6-7 joint velocities, 8-9 fingertip - target. The arm's own features are 0-3 and 6-7;
      # the target is task-specific, so the inverse model never sees it.
      agent_features: 0-3,6-7
      std_head: input          # per-input std: the audit ranks by it, and cloning drops by it
      ensemble: 5              # five inverse models label by their mixture: reports/ensemble
      lr_schedule: cosine      # a fixed 150 epochs, annealed: the labels of early stopping at a
      max_epochs: 150          # constant rate in fewer steps (reports/exploration/idmcosine150)
      patience: 150
    policy:
      batch_size: 32
      weighting: drop          # without the least certain labels: reports/uncertainty_reacher20.json
      max_epochs: 2000
      patience: 50
      ensemble: 5              # five policies acting by their mean action: reports/ensemble
    evaluate:
      episodes: 1000           # 50-step episodes are cheap
    bco_alpha:
      demo_counts: [1, 5, 10, 15]
      patience: 10
      eval_episodes: 100

  acrobot:
    env_id: Acrobot-v1
    expert:
      hyperparams:               # rl-zoo3 hyperparams/trpo.yml, Acrobot-v1
        policy: MlpPolicy
        normalize: true
        n_envs: 2
        n_timesteps: 100000
        n_steps: 1024
    demos:
      episodes: 10
      max_transitions: 500     # an Acrobot episode is at most 500 steps
    explore:
      steps: 5000
    inverse_model:
      form: forward            # by Bayes: labels swings faster than the explored ones more often
      prior: demos             # right, under the demonstrator's action frequencies fitted to the
      hidden: 256,256          # demos (docs/guides/exploration.md, Acrobot)
      lr_schedule: cosine
      max_epochs: 300
      patience: 300

  ant:
    env_id: Ant-v5
    expert:
      stop_at_return: 3000       # mean training return of the last 100 episodes
      checkpoint_every: 250000
      hyperparams:               # rl-zoo3 hyperparams/trpo.yml, Ant-v4, with a longer budget
        policy: MlpPolicy
        normalize: true
        n_envs: 2
        n_timesteps: 6000000
        batch_size: 128
        n_steps: 1024
        gamma: 0.99
        gae_lambda: 0.95
        sub_sampling_factor: 1
        cg_max_steps: 25
        cg_damping: 0.1
        n_critic_updates: 20
        learning_rate: 0.001
    demos:
      episodes: 20
      max_transitions: 1000    # whole 1000-step episodes (the paper's Figure 5 cut them to 50)
    explore:
      steps: 500000            # paper: 5e5
    inverse_model:             # 105-dim Ant-v5 observation, every feature is the agent's
      batch_size: 1024         # 350k samples: larger steps, annealed, learn them in 40 epochs
      lr: 0.003
      lr_schedule: cosine
      std_head: input          # per-input std: the audit ranks by it, and cloning drops by it
      max_epochs: 40
      patience: 10
    policy:
      weighting: drop          # 5 seeds: 1.054 +/- 0.030 against the paper's 1.023 +/- 0.015
    bco_alpha:                 # paper: 5, 10, 15, 20 demos (each run takes minutes here)
      max_iterations: 10
      patience: 5
      eval_episodes: 10
      refit_max_epochs: 20
      refit_samples: 20000     # each refit epoch a fresh draw from the 500k+ samples

# BCO(alpha): the paper's Table 1 values, run by the study (paper/dvc.yaml, `dvc repro -P`).
# M = alpha * |I_pre| post-demonstration interactions per iteration; each domain's bco_alpha
# block sets its demo counts, stopping rules and the tool's own alpha.
bco_alpha:
  alphas: [0.002, 0.004, 0.01]
