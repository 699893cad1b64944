#!/usr/bin/env bash
# BCO(0) over several seeds for one domain of params.yaml: the explore, inverse-model and policy
# seeds vary together (seed s for all three); the demos and the evaluation episodes stay those of
# the pipeline. Needs `dvc repro demos@DOMAIN` first. Prints one line per seed and the mean.
#   usage: scripts/bco0_seed_sweep.sh DOMAIN [N_SEEDS] [WORK_DIR]
set -euo pipefail
dom=$1; n=${2:-5}; work=${3:-/tmp/bco-sweep}
val() { python -c "import yaml,sys; d=yaml.safe_load(open('params.yaml'))['domains']['$dom']
for k in '$1'.split('.'): d=d[k]
print(d)"; }
train_flags() {  # the training flags of params.yaml section $1
  for k in hidden activation lr batch_size max_epochs patience val_fraction; do
    printf -- "--%s %s " "${k//_/-}" "$(val "$1.$k")"
  done
}
env_id=$(val env_id); steps=$(val explore.steps); feats=$(val inverse_model.agent_features)
for ((s = 0; s < n; s++)); do
  d=$work/$dom/seed$s; mkdir -p "$d"
  cp "data/$dom/demos.parquet" "data/$dom/demo_actions.withheld.parquet" "$d/"
  {
    bco explore --env "$env_id" --steps "$steps" --seed $s --out "$d/exploration.parquet"
    # shellcheck disable=SC2046
    bco fit-inverse-model --transitions "$d/exploration.parquet" --agent-features "$feats" \
      $(train_flags inverse_model) --seed $s
    bco infer-demo-actions --demos "$d/demos.parquet" --episodes "$(val demos.used)"
    bco score-inference --inferred "$d/inferred_actions.parquet"
    # shellcheck disable=SC2046
    bco behavioral-clone --inferred "$d/inferred_actions.parquet" $(train_flags policy) --seed $s
    bco evaluate --policy "$d/policy.safetensors" --episodes "$(val evaluate.episodes)" \
      --seed "$(val evaluate.seed)" --expert-summary "data/experts/$dom/expert.json"
  } > "$d/log.txt" 2>&1
done
python - "$work/$dom" "$n" <<'PY'
import json, sys
import numpy as np
root, n = sys.argv[1], int(sys.argv[2])
scores, accs = [], []
for s in range(n):
    e = json.load(open(f"{root}/seed{s}/metrics/evaluate.json"))
    i = json.load(open(f"{root}/seed{s}/metrics/inference.json"))
    # accuracy for discrete actions, mean absolute error for continuous ones
    kind = "accuracy" if "accuracy" in i else "mae"
    scores.append(e["normalized_score"]); accs.append(i[kind])
    print(f"seed {s}: return {e['mean_return']:.2f} over {e['episodes']} episodes, "
          f"normalized {e['normalized_score']:.3f}, inferred-action {kind} {i[kind]:.4f}")
se = lambda x: np.std(x, ddof=1) / np.sqrt(len(x)) if len(x) > 1 else 0.0
print(f"mean over {n} seeds: normalized {np.mean(scores):.3f} +/- {se(scores):.3f} (s.e.), "
      f"inferred-action {kind} {np.mean(accs):.4f} +/- {se(accs):.4f}")
PY
