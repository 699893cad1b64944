# BCO(0) for every domain in params.yaml. Values reach the code through the command lines, so a
# changed value reruns exactly the stage that uses it (and what depends on that stage's output).
# Experts are inputs committed in git (`bco expert train <domain>`), not stages.
# Shareable pre-demonstration inverse models, by name: `dvc artifacts get <repo> <name>`.
artifacts:
  cartpole-inverse-model:
    path: data/cartpole/inverse_model.safetensors
    type: model
    desc: BCO pre-demonstration inverse dynamics model for CartPole-v1 (agent-specific features)
    labels: [inverse-model, cartpole]
  mountaincar-inverse-model:
    path: data/mountaincar/inverse_model.safetensors
    type: model
    desc: BCO pre-demonstration inverse dynamics model for MountainCar-v0 (agent-specific features)
    labels: [inverse-model, mountaincar]
  reacher-inverse-model:
    path: data/reacher/inverse_model.safetensors
    type: model
    desc: BCO pre-demonstration inverse dynamics model for Reacher-v5 (agent-specific features)
    labels: [inverse-model, reacher]
  ant-inverse-model:
    path: data/ant/inverse_model.safetensors
    type: model
    desc: BCO pre-demonstration inverse dynamics model for Ant-v5 (agent-specific features)
    labels: [inverse-model, ant]

stages:
  # params.yaml against its schema (unknown keys, types, ranges) before any work: the first
  # stages depend on its stamp, so a bad params file stops `dvc repro` here. The stamp's content
  # is fixed, so a valid change of params reruns only the stages that use the changed value.
  check-params:
    cmd: bco check-params params.yaml --stamp data/params.checked
    deps:
      - params.yaml
    outs:
      - data/params.checked

  demos:
    foreach: ${domains}
    do:
      cmd: >-
        bco demos --expert data/experts/${key}/policy.safetensors
        --episodes ${item.demos.episodes} --max-transitions ${item.demos.max_transitions}
        --seed ${item.demos.seed}
        --out data/${key}/demos.parquet --actions-out data/${key}/demo_actions.withheld.parquet
      deps:
        - data/params.checked
        - data/experts/${key}/policy.safetensors
      outs:
        - data/${key}/demos.parquet
        - data/${key}/demo_actions.withheld.parquet

  explore:
    foreach: ${domains}
    do:
      cmd: >-
        bco explore --env ${item.env_id} --steps ${item.explore.steps} --seed ${item.explore.seed}
        --out data/${key}/exploration.parquet
      deps:
        - data/params.checked
      outs:
        - data/${key}/exploration.parquet

  fit-inverse-model:
    foreach: ${domains}
    do:
      cmd: >-
        bco fit-inverse-model --transitions data/${key}/exploration.parquet
        --agent-features ${item.inverse_model.agent_features}
        --hidden ${item.inverse_model.hidden} --activation ${item.inverse_model.activation}
        --lr ${item.inverse_model.lr} --batch-size ${item.inverse_model.batch_size}
        --max-epochs ${item.inverse_model.max_epochs} --patience ${item.inverse_model.patience}
        --val-fraction ${item.inverse_model.val_fraction} --seed ${item.inverse_model.seed}
        --out data/${key}/inverse_model.safetensors
        --metrics-out data/${key}/metrics/inverse_model.json
      deps:
        - data/${key}/exploration.parquet
      outs:
        - data/${key}/inverse_model.safetensors
      metrics:
        - data/${key}/metrics/inverse_model.json:
            cache: false

  infer-demo-actions:
    foreach: ${domains}
    do:
      cmd: >-
        bco infer-demo-actions --demos data/${key}/demos.parquet --episodes ${item.demos.used}
        --model data/${key}/inverse_model.safetensors --out data/${key}/inferred_actions.parquet
      deps:
        - data/${key}/demos.parquet
        - data/${key}/inverse_model.safetensors
      outs:
        - data/${key}/inferred_actions.parquet

  # An audit, not a BCO step: the only stage that reads the withheld true actions, and nothing
  # downstream depends on it.
  score-inference:
    foreach: ${domains}
    do:
      cmd: >-
        bco score-inference --inferred data/${key}/inferred_actions.parquet
        --true-actions data/${key}/demo_actions.withheld.parquet
        --out data/${key}/metrics/inference.json
      deps:
        - data/${key}/inferred_actions.parquet
        - data/${key}/demo_actions.withheld.parquet
      metrics:
        - data/${key}/metrics/inference.json:
            cache: false

  behavioral-clone:
    foreach: ${domains}
    do:
      cmd: >-
        bco behavioral-clone --inferred data/${key}/inferred_actions.parquet
        --hidden ${item.policy.hidden} --activation ${item.policy.activation}
        --lr ${item.policy.lr} --batch-size ${item.policy.batch_size}
        --max-epochs ${item.policy.max_epochs} --patience ${item.policy.patience}
        --val-fraction ${item.policy.val_fraction} --seed ${item.policy.seed}
        --out data/${key}/policy.safetensors --metrics-out data/${key}/metrics/policy.json
      deps:
        - data/${key}/inferred_actions.parquet
      outs:
        - data/${key}/policy.safetensors
      metrics:
        - data/${key}/metrics/policy.json:
            cache: false

  evaluate:
    foreach: ${domains}
    do:
      cmd: >-
        bco evaluate --policy data/${key}/policy.safetensors
        --episodes ${item.evaluate.episodes} --seed ${item.evaluate.seed}
        --expert-summary data/experts/${key}/expert.json
        --out data/${key}/returns.parquet --metrics-out data/${key}/metrics/evaluate.json
      deps:
        - data/${key}/policy.safetensors
        - data/experts/${key}/expert.json
      outs:
        - data/${key}/returns.parquet
      metrics:
        - data/${key}/metrics/evaluate.json:
            cache: false

  # Baseline BC: the same policy class cloned from the TRUE demo actions, on the same demos.
  # Besides score-inference, the only stage that reads the withheld actions (by design).
  bc:
    foreach: ${domains}
    do:
      cmd: >-
        bco bc --demos data/${key}/demos.parquet --episodes ${item.demos.used}
        --true-actions data/${key}/demo_actions.withheld.parquet
        --hidden ${item.policy.hidden} --activation ${item.policy.activation}
        --lr ${item.policy.lr} --batch-size ${item.policy.batch_size}
        --max-epochs ${item.policy.max_epochs} --patience ${item.policy.patience}
        --val-fraction ${item.policy.val_fraction} --seed ${item.policy.seed}
        --out data/${key}/bc/policy.safetensors --metrics-out data/${key}/metrics/bc.json
      deps:
        - data/${key}/demos.parquet
        - data/${key}/demo_actions.withheld.parquet
      outs:
        - data/${key}/bc/policy.safetensors
      metrics:
        - data/${key}/metrics/bc.json:
            cache: false

  evaluate-bc:
    foreach: ${domains}
    do:
      cmd: >-
        bco evaluate --policy data/${key}/bc/policy.safetensors
        --episodes ${item.evaluate.episodes} --seed ${item.evaluate.seed}
        --expert-summary data/experts/${key}/expert.json
        --out data/${key}/bc/returns.parquet --metrics-out data/${key}/metrics/bc_evaluate.json
      deps:
        - data/${key}/bc/policy.safetensors
        - data/experts/${key}/expert.json
      outs:
        - data/${key}/bc/returns.parquet
      metrics:
        - data/${key}/metrics/bc_evaluate.json:
            cache: false

  # Baseline GAIL: a discriminator on (s, a), with the TRUE demo actions.
  # Generator: TRPO with the expert's rl-zoo3 block; budget and curve from adversarial.
  gail:
    foreach: ${domains}
    do:
      cmd: >-
        bco imitate gail --demos data/${key}/demos.parquet --episodes ${item.demos.used}
        --true-actions data/${key}/demo_actions.withheld.parquet
        --generator params.yaml:domains.${key}.expert.hyperparams
        --timesteps ${item.adversarial.timesteps} --eval-every ${item.adversarial.eval_every}
        --eval-episodes ${item.adversarial.eval_episodes}
        --disc-hidden ${item.adversarial.disc_hidden} --disc-lr ${item.adversarial.disc_lr}
        --disc-epochs ${item.adversarial.disc_epochs} --fem-decay ${item.adversarial.fem_decay}
        --reward-sign ${item.adversarial.reward_sign} --reward-features ${item.adversarial.reward_features}
        --seed ${item.adversarial.seed}
        --expert-summary data/experts/${key}/expert.json
        --out data/${key}/gail/policy.safetensors --metrics-out data/${key}/metrics/gail.json
      params:
        - domains.${key}.expert.hyperparams
      deps:
        - data/${key}/demos.parquet
        - data/${key}/demo_actions.withheld.parquet
        - data/experts/${key}/expert.json
      outs:
        - data/${key}/gail/policy.safetensors
      metrics:
        - data/${key}/metrics/gail.json:
            cache: false
      plots:
        - data/${key}/metrics/gail.curve.json:
            cache: false
            x: post_demo_interactions
            y: normalized_score

  evaluate-gail:
    foreach: ${domains}
    do:
      cmd: >-
        bco evaluate --policy data/${key}/gail/policy.safetensors
        --episodes ${item.evaluate.episodes} --seed ${item.evaluate.seed}
        --expert-summary data/experts/${key}/expert.json
        --out data/${key}/gail/returns.parquet --metrics-out data/${key}/metrics/gail_evaluate.json
      deps:
        - data/${key}/gail/policy.safetensors
        - data/experts/${key}/expert.json
      outs:
        - data/${key}/gail/returns.parquet
      metrics:
        - data/${key}/metrics/gail_evaluate.json:
            cache: false

  # Baseline GAIfO: a discriminator on (s, s'), state-only like BCO.
  # Generator: TRPO with the expert's rl-zoo3 block; budget and curve from adversarial.
  gaifo:
    foreach: ${domains}
    do:
      cmd: >-
        bco imitate gaifo --demos data/${key}/demos.parquet --episodes ${item.demos.used}
        --generator params.yaml:domains.${key}.expert.hyperparams
        --timesteps ${item.adversarial.timesteps} --eval-every ${item.adversarial.eval_every}
        --eval-episodes ${item.adversarial.eval_episodes}
        --disc-hidden ${item.adversarial.disc_hidden} --disc-lr ${item.adversarial.disc_lr}
        --disc-epochs ${item.adversarial.disc_epochs} --fem-decay ${item.adversarial.fem_decay}
        --reward-sign ${item.adversarial.reward_sign} --reward-features ${item.adversarial.reward_features}
        --seed ${item.adversarial.seed}
        --expert-summary data/experts/${key}/expert.json
        --out data/${key}/gaifo/policy.safetensors --metrics-out data/${key}/metrics/gaifo.json
      params:
        - domains.${key}.expert.hyperparams
      deps:
        - data/${key}/demos.parquet
        - data/experts/${key}/expert.json
      outs:
        - data/${key}/gaifo/policy.safetensors
      metrics:
        - data/${key}/metrics/gaifo.json:
            cache: false
      plots:
        - data/${key}/metrics/gaifo.curve.json:
            cache: false
            x: post_demo_interactions
            y: normalized_score

  evaluate-gaifo:
    foreach: ${domains}
    do:
      cmd: >-
        bco evaluate --policy data/${key}/gaifo/policy.safetensors
        --episodes ${item.evaluate.episodes} --seed ${item.evaluate.seed}
        --expert-summary data/experts/${key}/expert.json
        --out data/${key}/gaifo/returns.parquet --metrics-out data/${key}/metrics/gaifo_evaluate.json
      deps:
        - data/${key}/gaifo/policy.safetensors
        - data/experts/${key}/expert.json
      outs:
        - data/${key}/gaifo/returns.parquet
      metrics:
        - data/${key}/metrics/gaifo_evaluate.json:
            cache: false

  # Baseline FEM: a linear reward on features of (s, a), with the TRUE demo actions.
  # Generator: TRPO with the expert's rl-zoo3 block; budget and curve from adversarial.
  fem:
    foreach: ${domains}
    do:
      cmd: >-
        bco imitate fem --demos data/${key}/demos.parquet --episodes ${item.demos.used}
        --true-actions data/${key}/demo_actions.withheld.parquet
        --generator params.yaml:domains.${key}.expert.hyperparams
        --timesteps ${item.adversarial.timesteps} --eval-every ${item.adversarial.eval_every}
        --eval-episodes ${item.adversarial.eval_episodes}
        --disc-hidden ${item.adversarial.disc_hidden} --disc-lr ${item.adversarial.disc_lr}
        --disc-epochs ${item.adversarial.disc_epochs} --fem-decay ${item.adversarial.fem_decay}
        --reward-sign ${item.adversarial.reward_sign} --reward-features ${item.adversarial.reward_features}
        --seed ${item.adversarial.seed}
        --expert-summary data/experts/${key}/expert.json
        --out data/${key}/fem/policy.safetensors --metrics-out data/${key}/metrics/fem.json
      params:
        - domains.${key}.expert.hyperparams
      deps:
        - data/${key}/demos.parquet
        - data/${key}/demo_actions.withheld.parquet
        - data/experts/${key}/expert.json
      outs:
        - data/${key}/fem/policy.safetensors
      metrics:
        - data/${key}/metrics/fem.json:
            cache: false
      plots:
        - data/${key}/metrics/fem.curve.json:
            cache: false
            x: post_demo_interactions
            y: normalized_score

  evaluate-fem:
    foreach: ${domains}
    do:
      cmd: >-
        bco evaluate --policy data/${key}/fem/policy.safetensors
        --episodes ${item.evaluate.episodes} --seed ${item.evaluate.seed}
        --expert-summary data/experts/${key}/expert.json
        --out data/${key}/fem/returns.parquet --metrics-out data/${key}/metrics/fem_evaluate.json
      deps:
        - data/${key}/fem/policy.safetensors
        - data/experts/${key}/expert.json
      outs:
        - data/${key}/fem/returns.parquet
      metrics:
        - data/${key}/metrics/fem_evaluate.json:
            cache: false

  # BCO(alpha) for cartpole: one stage per alpha x demo count, named improve-cartpole@<alpha>-<demos>.
  # It reads BCO(0)'s artifacts, so changing alpha reruns only these stages.
  improve-cartpole:
    matrix:
      alpha: ${bco_alpha.alphas}
      demos: ${domains.cartpole.bco_alpha.demo_counts}
    cmd: >-
      bco improve --alpha ${item.alpha} --demo-episodes ${item.demos}
      --exploration data/cartpole/exploration.parquet
      --inverse-model data/cartpole/inverse_model.safetensors --demos data/cartpole/demos.parquet
      --expert-summary data/experts/cartpole/expert.json
      --max-iterations ${domains.cartpole.bco_alpha.max_iterations}
      --patience ${domains.cartpole.bco_alpha.patience}
      --eval-episodes ${domains.cartpole.bco_alpha.eval_episodes}
      --final-episodes ${domains.cartpole.evaluate.episodes} --final-seed ${domains.cartpole.evaluate.seed}
      --hidden ${domains.cartpole.policy.hidden} --activation ${domains.cartpole.policy.activation}
      --lr ${domains.cartpole.policy.lr} --batch-size ${domains.cartpole.policy.batch_size}
      --max-epochs ${domains.cartpole.policy.max_epochs}
      --policy-patience ${domains.cartpole.policy.patience}
      --val-fraction ${domains.cartpole.policy.val_fraction}
      --idm-lr ${domains.cartpole.inverse_model.lr}
      --idm-batch-size ${domains.cartpole.inverse_model.batch_size}
      --refit-max-epochs ${domains.cartpole.bco_alpha.refit_max_epochs}
      --refit-patience ${domains.cartpole.bco_alpha.refit_patience}
      --seed ${domains.cartpole.bco_alpha.seed}
      --out data/cartpole/bco_alpha/a${item.alpha}-d${item.demos}
      --metrics-out data/cartpole/metrics/bco_alpha/a${item.alpha}-d${item.demos}.json
    deps:
      - data/cartpole/exploration.parquet
      - data/cartpole/inverse_model.safetensors
      - data/cartpole/demos.parquet
      - data/experts/cartpole/expert.json
    outs:
      - data/cartpole/bco_alpha/a${item.alpha}-d${item.demos}
    metrics:
      - data/cartpole/metrics/bco_alpha/a${item.alpha}-d${item.demos}.json:
          cache: false
    plots:
      - data/cartpole/metrics/bco_alpha/a${item.alpha}-d${item.demos}.iterations.json:
          cache: false
          x: post_demo_interactions
          y: normalized_score

  # BCO(alpha) for mountaincar: one stage per alpha x demo count, named improve-mountaincar@<alpha>-<demos>.
  # It reads BCO(0)'s artifacts, so changing alpha reruns only these stages.
  improve-mountaincar:
    matrix:
      alpha: ${bco_alpha.alphas}
      demos: ${domains.mountaincar.bco_alpha.demo_counts}
    cmd: >-
      bco improve --alpha ${item.alpha} --demo-episodes ${item.demos}
      --exploration data/mountaincar/exploration.parquet
      --inverse-model data/mountaincar/inverse_model.safetensors --demos data/mountaincar/demos.parquet
      --expert-summary data/experts/mountaincar/expert.json
      --max-iterations ${domains.mountaincar.bco_alpha.max_iterations}
      --patience ${domains.mountaincar.bco_alpha.patience}
      --eval-episodes ${domains.mountaincar.bco_alpha.eval_episodes}
      --final-episodes ${domains.mountaincar.evaluate.episodes} --final-seed ${domains.mountaincar.evaluate.seed}
      --hidden ${domains.mountaincar.policy.hidden} --activation ${domains.mountaincar.policy.activation}
      --lr ${domains.mountaincar.policy.lr} --batch-size ${domains.mountaincar.policy.batch_size}
      --max-epochs ${domains.mountaincar.policy.max_epochs}
      --policy-patience ${domains.mountaincar.policy.patience}
      --val-fraction ${domains.mountaincar.policy.val_fraction}
      --idm-lr ${domains.mountaincar.inverse_model.lr}
      --idm-batch-size ${domains.mountaincar.inverse_model.batch_size}
      --refit-max-epochs ${domains.mountaincar.bco_alpha.refit_max_epochs}
      --refit-patience ${domains.mountaincar.bco_alpha.refit_patience}
      --seed ${domains.mountaincar.bco_alpha.seed}
      --out data/mountaincar/bco_alpha/a${item.alpha}-d${item.demos}
      --metrics-out data/mountaincar/metrics/bco_alpha/a${item.alpha}-d${item.demos}.json
    deps:
      - data/mountaincar/exploration.parquet
      - data/mountaincar/inverse_model.safetensors
      - data/mountaincar/demos.parquet
      - data/experts/mountaincar/expert.json
    outs:
      - data/mountaincar/bco_alpha/a${item.alpha}-d${item.demos}
    metrics:
      - data/mountaincar/metrics/bco_alpha/a${item.alpha}-d${item.demos}.json:
          cache: false
    plots:
      - data/mountaincar/metrics/bco_alpha/a${item.alpha}-d${item.demos}.iterations.json:
          cache: false
          x: post_demo_interactions
          y: normalized_score

  # BCO(alpha) for reacher: one stage per alpha x demo count, named improve-reacher@<alpha>-<demos>.
  # It reads BCO(0)'s artifacts, so changing alpha reruns only these stages.
  improve-reacher:
    matrix:
      alpha: ${bco_alpha.alphas}
      demos: ${domains.reacher.bco_alpha.demo_counts}
    cmd: >-
      bco improve --alpha ${item.alpha} --demo-episodes ${item.demos}
      --exploration data/reacher/exploration.parquet
      --inverse-model data/reacher/inverse_model.safetensors --demos data/reacher/demos.parquet
      --expert-summary data/experts/reacher/expert.json
      --max-iterations ${domains.reacher.bco_alpha.max_iterations}
      --patience ${domains.reacher.bco_alpha.patience}
      --eval-episodes ${domains.reacher.bco_alpha.eval_episodes}
      --final-episodes ${domains.reacher.evaluate.episodes} --final-seed ${domains.reacher.evaluate.seed}
      --hidden ${domains.reacher.policy.hidden} --activation ${domains.reacher.policy.activation}
      --lr ${domains.reacher.policy.lr} --batch-size ${domains.reacher.policy.batch_size}
      --max-epochs ${domains.reacher.policy.max_epochs}
      --policy-patience ${domains.reacher.policy.patience}
      --val-fraction ${domains.reacher.policy.val_fraction}
      --idm-lr ${domains.reacher.inverse_model.lr}
      --idm-batch-size ${domains.reacher.inverse_model.batch_size}
      --refit-max-epochs ${domains.reacher.bco_alpha.refit_max_epochs}
      --refit-patience ${domains.reacher.bco_alpha.refit_patience}
      --seed ${domains.reacher.bco_alpha.seed}
      --out data/reacher/bco_alpha/a${item.alpha}-d${item.demos}
      --metrics-out data/reacher/metrics/bco_alpha/a${item.alpha}-d${item.demos}.json
    deps:
      - data/reacher/exploration.parquet
      - data/reacher/inverse_model.safetensors
      - data/reacher/demos.parquet
      - data/experts/reacher/expert.json
    outs:
      - data/reacher/bco_alpha/a${item.alpha}-d${item.demos}
    metrics:
      - data/reacher/metrics/bco_alpha/a${item.alpha}-d${item.demos}.json:
          cache: false
    plots:
      - data/reacher/metrics/bco_alpha/a${item.alpha}-d${item.demos}.iterations.json:
          cache: false
          x: post_demo_interactions
          y: normalized_score

  # BCO(alpha) for ant: one stage per alpha x demo count, named improve-ant@<alpha>-<demos>.
  # It reads BCO(0)'s artifacts, so changing alpha reruns only these stages.
  improve-ant:
    matrix:
      alpha: ${bco_alpha.alphas}
      demos: ${domains.ant.bco_alpha.demo_counts}
    cmd: >-
      bco improve --alpha ${item.alpha} --demo-episodes ${item.demos}
      --exploration data/ant/exploration.parquet
      --inverse-model data/ant/inverse_model.safetensors --demos data/ant/demos.parquet
      --expert-summary data/experts/ant/expert.json
      --max-iterations ${domains.ant.bco_alpha.max_iterations}
      --patience ${domains.ant.bco_alpha.patience}
      --eval-episodes ${domains.ant.bco_alpha.eval_episodes}
      --final-episodes ${domains.ant.evaluate.episodes} --final-seed ${domains.ant.evaluate.seed}
      --hidden ${domains.ant.policy.hidden} --activation ${domains.ant.policy.activation}
      --lr ${domains.ant.policy.lr} --batch-size ${domains.ant.policy.batch_size}
      --max-epochs ${domains.ant.policy.max_epochs}
      --policy-patience ${domains.ant.policy.patience}
      --val-fraction ${domains.ant.policy.val_fraction}
      --idm-lr ${domains.ant.inverse_model.lr}
      --idm-batch-size ${domains.ant.inverse_model.batch_size}
      --refit-max-epochs ${domains.ant.bco_alpha.refit_max_epochs}
      --refit-patience ${domains.ant.bco_alpha.refit_patience}
      --seed ${domains.ant.bco_alpha.seed}
      --out data/ant/bco_alpha/a${item.alpha}-d${item.demos}
      --metrics-out data/ant/metrics/bco_alpha/a${item.alpha}-d${item.demos}.json
    deps:
      - data/ant/exploration.parquet
      - data/ant/inverse_model.safetensors
      - data/ant/demos.parquet
      - data/experts/ant/expert.json
    outs:
      - data/ant/bco_alpha/a${item.alpha}-d${item.demos}
    metrics:
      - data/ant/metrics/bco_alpha/a${item.alpha}-d${item.demos}.json:
          cache: false
    plots:
      - data/ant/metrics/bco_alpha/a${item.alpha}-d${item.demos}.iterations.json:
          cache: false
          x: post_demo_interactions
          y: normalized_score

  # Tables and figures from every metrics file and the seed sweeps (data/sweeps, written by
  # scripts/sweep.py). Committed in git: reports/results.md, reports/figures/*.png.
  report:
    cmd: bco report --data data --params params.yaml --out-dir reports
    deps:
      - data/cartpole/metrics
      - data/mountaincar/metrics
      - data/reacher/metrics
      - data/ant/metrics
      - data/sweeps
    params:
      - domains
    outs:
      - reports/results.md:
          cache: false
      - reports/figures:
          cache: false
    plots:
      - reports/plots/by_demos.json:
          cache: false
          template: scatter
          x: demos
          y: normalized_score
      - reports/plots/by_interactions.json:
          cache: false
          template: scatter
          x: post_demo_interactions
          y: normalized_score

# `dvc plots show`: the report's figures beside the per-stage curves declared above.
plots:
  - reports/figures/interactions.png
  - reports/figures/demos.png
  - reports/figures/bco_alpha.png
