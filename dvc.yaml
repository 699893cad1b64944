# BCO(0) for every domain in params.yaml. Values reach the code through the command lines, so a
# changed value reruns exactly the stage that uses it (and what depends on that stage's output).
# Experts are inputs committed in git (`bco expert train <domain>`), not stages.
stages:
  demos:
    foreach: ${domains}
    do:
      cmd: >-
        bco demos --expert data/experts/${key}/policy.safetensors
        --episodes ${item.demos.episodes} --max-transitions ${item.demos.max_transitions}
        --seed ${item.demos.seed}
        --out data/${key}/demos.parquet --actions-out data/${key}/demo_actions.withheld.parquet
      deps:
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
        bco infer-demo-actions --demos data/${key}/demos.parquet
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
