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
      episodes: 10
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

