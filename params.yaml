# Every number the pipeline uses. One entry per domain; a new environment is a new entry here.
# dvc.yaml interpolates these into the `bco` command lines, so DVC reruns exactly the stages
# whose command changed.

domains:
  cartpole:
    env_id: CartPole-v1
    expert:                      # `bco expert train cartpole`; not part of `dvc repro`
      seed: 0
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
      episodes: 10               # recorded; the largest demo count below
      used: 10                   # BCO(0) uses the first `used` trajectories
      max_transitions: 500       # per trajectory; a CartPole episode is at most 500 steps
      seed: 100
    explore:
      steps: 1000                # |I_pre| (paper: 1000)
      seed: 0
    inverse_model:
      agent_features: all
      hidden: linear             # paper: linear models for CartPole
      activation: leaky_relu
      lr: 0.01
      batch_size: 64
      max_epochs: 500
      patience: 20
      val_fraction: 0.3
      seed: 0
    policy:
      hidden: linear
      activation: leaky_relu
      lr: 0.01
      batch_size: 64
      max_epochs: 500
      patience: 20
      val_fraction: 0.3
      seed: 0
    evaluate:
      episodes: 100              # the paper used 5000
      seed: 1000000
    adversarial:               # GAIL, GAIfO, FEM (`bco imitate`); generator: the expert's TRPO block
      timesteps: 100000         # reduced budget (post-demo interactions); full: 1000000
      eval_every: 5000           # learning-curve point (Figure 3) every N generator steps
      eval_episodes: 10           # per curve point, counted apart as evaluation interactions
      disc_hidden: 100,100       # GAIL / GAIfO discriminator (tanh), as in Ho and Ermon 2016
      disc_lr: 0.0003
      disc_epochs: 1             # discriminator passes over each rollout
      fem_decay: 0.9             # FEM: running mean of the policy's feature expectations
      reward_sign: positive        # falling ends the episode: reward surviving
      reward_features: all       # observation indices the reward model sees
      seed: 0
    bco_alpha:                 # `bco improve`, one run per alpha x demo count
      demo_counts: [10]
      max_iterations: 30
      patience: 15               # iterations without a better per-iteration score
      eval_episodes: 20          # per iteration, to judge improvement (counted apart)
      refit_max_epochs: 100         # IDM and policy refits continue from the last weights
      refit_patience: 5
      seed: 0

  mountaincar:
    env_id: MountainCar-v0
    expert:
      seed: 0
      hyperparams:               # rl-zoo3 hyperparams/trpo.yml, MountainCar-v0
        policy: MlpPolicy
        normalize: true
        n_envs: 2
        n_timesteps: 100000
        n_steps: 1024
        n_critic_updates: 20
    demos:
      episodes: 10
      used: 10
      max_transitions: 200
      seed: 100
    explore:
      steps: 2000                # paper: 2000
      seed: 0
    inverse_model:
      agent_features: all
      hidden: 8,8                # paper: 2 hidden layers of 8 LeakyReLU units
      activation: leaky_relu
      lr: 0.01
      batch_size: 64
      max_epochs: 1000
      patience: 30
      val_fraction: 0.3
      seed: 0
    policy:
      hidden: 8,8
      activation: leaky_relu
      lr: 0.01
      batch_size: 64
      max_epochs: 1000
      patience: 30
      val_fraction: 0.3
      seed: 0
    evaluate:
      episodes: 100
      seed: 1000000
    adversarial:               # GAIL, GAIfO, FEM (`bco imitate`); generator: the expert's TRPO block
      timesteps: 300000         # reduced budget (post-demo interactions); full: 3000000
      eval_every: 10000           # learning-curve point (Figure 3) every N generator steps
      eval_episodes: 10           # per curve point, counted apart as evaluation interactions
      disc_hidden: 100,100       # GAIL / GAIfO discriminator (tanh), as in Ho and Ermon 2016
      disc_lr: 0.0003
      disc_epochs: 1             # discriminator passes over each rollout
      fem_decay: 0.9             # FEM: running mean of the policy's feature expectations
      reward_sign: negative        # reaching the flag ends the episode: reward ending
      reward_features: all       # observation indices the reward model sees
      seed: 0
    bco_alpha:                 # `bco improve`, one run per alpha x demo count
      demo_counts: [1, 4, 7, 10]
      max_iterations: 60
      patience: 15               # iterations without a better per-iteration score
      eval_episodes: 20          # per iteration, to judge improvement (counted apart)
      refit_max_epochs: 100         # IDM and policy refits continue from the last weights
      refit_patience: 5
      seed: 0


  reacher:
    env_id: Reacher-v5
    expert:
      seed: 0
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
      used: 10
      max_transitions: 50        # a Reacher episode is 50 steps; the paper's Figure 5 used 50
      seed: 100
    explore:
      steps: 5000                # paper: 5000
      seed: 0
    inverse_model:
      # Reacher-v5 observation: 0-1 cos(joint), 2-3 sin(joint), 4-5 target position,
      # 6-7 joint velocities, 8-9 fingertip - target. The arm's own features are 0-3 and 6-7;
      # the target is task-specific, so the inverse model never sees it.
      agent_features: 0-3,6-7
      hidden: 100,100            # paper: 2 x 100 LeakyReLU
      activation: leaky_relu
      lr: 0.001
      batch_size: 64
      max_epochs: 1000
      patience: 30
      val_fraction: 0.3
      seed: 0
    policy:
      hidden: 32,32              # paper: 2 x 32 LeakyReLU, on the full state
      activation: leaky_relu
      lr: 0.001
      batch_size: 32
      max_epochs: 2000
      patience: 50
      val_fraction: 0.3
      seed: 0
    evaluate:
      episodes: 1000             # 50-step episodes are cheap; the paper used 5000
      seed: 1000000
    adversarial:               # GAIL, GAIfO, FEM (`bco imitate`); generator: the expert's TRPO block
      timesteps: 300000         # reduced budget (post-demo interactions); full: 3000000
      eval_every: 20000           # learning-curve point (Figure 3) every N generator steps
      eval_episodes: 20           # per curve point, counted apart as evaluation interactions
      disc_hidden: 100,100       # GAIL / GAIfO discriminator (tanh), as in Ho and Ermon 2016
      disc_lr: 0.0003
      disc_epochs: 1             # discriminator passes over each rollout
      fem_decay: 0.9             # FEM: running mean of the policy's feature expectations
      reward_sign: positive        # fixed 50-step episodes: the sign does not matter
      reward_features: all       # observation indices the reward model sees
      seed: 0
    bco_alpha:                 # `bco improve`, one run per alpha x demo count
      demo_counts: [1, 5, 10, 15]
      max_iterations: 30
      patience: 10               # iterations without a better per-iteration score
      eval_episodes: 100          # per iteration, to judge improvement (counted apart)
      refit_max_epochs: 100         # IDM and policy refits continue from the last weights
      refit_patience: 5
      seed: 0

  ant:
    env_id: Ant-v5
    expert:
      seed: 0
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
      used: 10
      max_transitions: 1000      # whole 1000-step episodes (the paper's Figure 5 cut them to 50)
      seed: 100
    explore:
      steps: 500000              # paper: 5e5
      seed: 0
    inverse_model:
      agent_features: all        # 105-dim Ant-v5 observation, every feature is the agent's
      hidden: 100,100
      activation: leaky_relu
      lr: 0.001
      batch_size: 256
      max_epochs: 200
      patience: 10
      val_fraction: 0.3
      seed: 0
    policy:
      hidden: 32,32
      activation: leaky_relu
      lr: 0.001
      batch_size: 64
      max_epochs: 1000
      patience: 30
      val_fraction: 0.3
      seed: 0
    evaluate:
      episodes: 100              # 1000-step episodes; the paper used 5000 (`--episodes 5000`)
      seed: 1000000
    adversarial:               # GAIL, GAIfO, FEM (`bco imitate`); generator: the expert's TRPO block
      timesteps: 500000         # reduced budget (post-demo interactions); full: 5000000
      eval_every: 25000           # learning-curve point (Figure 3) every N generator steps
      eval_episodes: 5           # per curve point, counted apart as evaluation interactions
      disc_hidden: 100,100       # GAIL / GAIfO discriminator (tanh), as in Ho and Ermon 2016
      disc_lr: 0.0003
      disc_epochs: 1             # discriminator passes over each rollout
      fem_decay: 0.9             # FEM: running mean of the policy's feature expectations
      reward_sign: positive        # falling ends the episode: reward surviving
      reward_features: all       # observation indices the reward model sees
      seed: 0
    bco_alpha:                 # `bco improve`, one run per alpha x demo count
      demo_counts: [10]          # paper: 5, 10, 15, 20 (each run takes minutes here)
      max_iterations: 10
      patience: 5                # iterations without a better per-iteration score
      eval_episodes: 10          # per iteration, to judge improvement (counted apart)
      refit_max_epochs: 20         # IDM and policy refits continue from the last weights
      refit_patience: 5
      seed: 0

# BCO(alpha): the paper's Table 1 values. M = alpha * |I_pre| post-demonstration interactions per
# iteration; each domain's bco_alpha block sets its demo counts and stopping rules.
bco_alpha:
  alphas: [0.002, 0.004, 0.01]
