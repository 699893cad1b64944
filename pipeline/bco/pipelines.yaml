# The stages of the two generated pipelines (bco.pipelines, `bco generate-dvc`), written as DVC
# writes them. In each command, `${key}` is the domain; `${item.<section>.<key>}` a value of the
# domain's params, which the generator points at where params.yaml writes it; `<settings:SLOT>`
# one group of the command's settings flags, by its slot (bco.flags.COMMAND_FLAGS; each group
# once); `{data}` the data folder
# as the stage's working folder sees it; `{scored}` and `{scored_file}` what scores are
# normalised by (the expert summary, or the imported demos) and the file it is read from;
# `{method}`, `{folder}` and `{metrics}` are filled in per stage.

check-params:
  comment: |-
    Both params files against their schemas (unknown keys, types, ranges), and the generated
    dvc.yaml files against them, before any work: the first stages depend on its stamp, so a
    bad params file stops `dvc repro` here. The stamp's content is fixed, so a valid change of
    params reruns only the stages that use the changed value.
  cmd:
  - bco generate-dvc --check
  - bco check-params params.yaml --study paper/params.yaml --stamp data/params.checked
  deps: [params.yaml, paper/params.yaml]
  outs: [data/params.checked]

tool:
  demos:
    comment: The expert's demonstrations; their actions are withheld in a file of their own.
    cmd: bco demos --expert data/experts/${key}/policy.safetensors <settings:demos>
      --out data/${key}/demos.parquet --actions-out data/${key}/demo_actions.withheld.parquet
    deps:
    - data/params.checked
    - data/experts/${key}/policy.safetensors
    outs:
    - data/${key}/demos.parquet
    - data/${key}/demo_actions.withheld.parquet
  import-demos:
    comment: |-
      Demonstrations recorded elsewhere (demos.source), imported; their actions, where the file
      has them, are withheld in a file of their own.
    cmd: bco demos import ${item.demos.source} --env ${item.env.env_id} <settings:import_demos>
      --out data/${key}/demos.parquet --actions-out data/${key}/demo_actions.withheld.parquet
    deps:
    - data/params.checked
    - ${item.demos.source}
    outs:
    - data/${key}/demos.parquet
    - data/${key}/demo_actions.withheld.parquet
  explore:
    comment: |-
      Pre-demonstration interaction: the random policy, |I_pre| steps (with strategy auto,
      chosen by how its candidates cover the demo states).
    cmd: bco explore --env ${item.env.env_id} <settings:explore> <settings:coverage>
      --demos data/${key}/demos.parquet --demo-episodes ${item.demos.used}
      --out data/${key}/exploration.parquet
    deps:
    - data/params.checked
    - data/${key}/demos.parquet
    outs:
    - data/${key}/exploration.parquet
  fit-inverse-model:
    comment: The inverse dynamics model M(a | s, s') on the exploration data.
    cmd: bco fit-inverse-model --transitions data/${key}/exploration.parquet <settings:inverse_model>
      --out data/${key}/inverse_model.safetensors
      --metrics-out data/${key}/metrics/inverse_model.json
    deps:
    - data/${key}/exploration.parquet
    outs:
    - data/${key}/inverse_model.safetensors
    metrics:
    - data/${key}/metrics/inverse_model.json
  infer-demo-actions:
    comment: The demonstrator's actions, inferred by the inverse model.
    cmd: bco infer-demo-actions --demos data/${key}/demos.parquet --episodes ${item.demos.used}
      --model data/${key}/inverse_model.safetensors --out data/${key}/inferred_actions.parquet
    deps:
    - data/${key}/demos.parquet
    - data/${key}/inverse_model.safetensors
    outs:
    - data/${key}/inferred_actions.parquet
  score-inference:
    comment: |-
      An audit, not a BCO step: the only stage that reads the withheld true actions,
      and nothing downstream depends on it. It also measures how the exploration covers
      the demo transitions, in the inverse model's input space.
    cmd: bco score-inference --inferred data/${key}/inferred_actions.parquet
      --true-actions data/${key}/demo_actions.withheld.parquet
      --exploration data/${key}/exploration.parquet --model data/${key}/inverse_model.safetensors
      --out data/${key}/metrics/inference.json
    deps:
    - data/${key}/inferred_actions.parquet
    - data/${key}/demo_actions.withheld.parquet
    - data/${key}/exploration.parquet
    - data/${key}/inverse_model.safetensors
    metrics:
    - data/${key}/metrics/inference.json
  behavioral-clone:
    comment: BCO(0)'s policy, cloned from the demo states and inferred actions.
    cmd: bco behavioral-clone --inferred data/${key}/inferred_actions.parquet <settings:policy>
      --out data/${key}/policy.safetensors --metrics-out data/${key}/metrics/policy.json
    deps:
    - data/${key}/inferred_actions.parquet
    outs:
    - data/${key}/policy.safetensors
    metrics:
    - data/${key}/metrics/policy.json
  evaluate:
    comment: BCO(0)'s policy against the expert (or the demonstrator) and random.
    evaluation: {folder: "", metrics: evaluate}
  bc:
    comment: |-
      Baseline BC: the same policy class cloned from the TRUE demo actions, on the same demos.
      Besides score-inference, the only stage that reads the withheld actions.
    cmd: bco bc --demos data/${key}/demos.parquet --episodes ${item.demos.used}
      --true-actions data/${key}/demo_actions.withheld.parquet <settings:policy>
      --out data/${key}/bc/policy.safetensors --metrics-out data/${key}/metrics/bc.json
    deps:
    - data/${key}/demos.parquet
    - data/${key}/demo_actions.withheld.parquet
    outs:
    - data/${key}/bc/policy.safetensors
    metrics:
    - data/${key}/metrics/bc.json
  evaluate-bc:
    comment: The BC baseline, by the same protocol.
    evaluation: {folder: bc/, metrics: bc_evaluate}
  bco-alpha:
    comment: |-
      BCO(alpha), the tool's run: bco_alpha.alpha with demos.used demos, from BCO(0)'s artifacts,
      its policy and evaluation included (iteration 0 is not cloned and evaluated again).
      The paper's Table 1 grid (every alpha x demo count) is the study's (paper/dvc.yaml).
    bco_alpha:
      demos: "${item.demos.used}"
      run: bco_alpha/tool
      metrics: bco_alpha
      bco0:
        policy: data/${key}/policy.safetensors
        evaluation: data/${key}/metrics/evaluate.json
    outs:
    - data/${key}/bco_alpha/tool
    metrics:
    - data/${key}/metrics/bco_alpha.json
    plots:
    - data/${key}/metrics/bco_alpha.iterations.json

evaluation:
  cmd: bco evaluate --policy {data}/${key}/{folder}policy.safetensors <settings:evaluate> {scored}
    --out {data}/${key}/{folder}returns.parquet --metrics-out {data}/${key}/metrics/{metrics}.json
  deps:
  - "{data}/${key}/{folder}policy.safetensors"
  - "{scored_file}"
  outs:
  - "{data}/${key}/{folder}returns.parquet"
  metrics:
  - "{data}/${key}/metrics/{metrics}.json"

bco_alpha:
  cmd: bco bco-alpha <settings:alpha> --demo-episodes {demos}
    --exploration {data}/{domain}/exploration.parquet
    --inverse-model {data}/{domain}/inverse_model.safetensors --demos {data}/{domain}/demos.parquet
    {scored} <settings:loop> <settings:final> <settings:policy_refits>
    <settings:inverse_model_refits> <settings:refits> <settings:weighting> {bco0}
    --out {data}/{domain}/{run} --metrics-out {data}/{domain}/metrics/{metrics}.json
  deps:
  - "{data}/{domain}/exploration.parquet"
  - "{data}/{domain}/inverse_model.safetensors"
  - "{data}/{domain}/demos.parquet"
  - "{scored_file}"

study:
  comment: |-
    {what}
    Generator: TRPO with the expert's rl-zoo3 block from params.yaml; budget and curve from paper/params.yaml.
  cmd: bco imitate {method} --demos ../data/${key}/demos.parquet --episodes ${item.demos.used}
    <true-actions> --generator ../params.yaml:domains.${key}.expert.hyperparams <settings:adversarial>
    --expert-summary ../data/experts/${key}/expert.json
    --out ../data/${key}/{method}/policy.safetensors --metrics-out ../data/${key}/metrics/{method}.json
  deps:
  - ../data/${key}/demos.parquet
  - <true-actions>
  - ../data/experts/${key}/expert.json
  outs:
  - "../data/${key}/{method}/policy.safetensors"
  metrics:
  - "../data/${key}/metrics/{method}.json"
  plots:
  - "../data/${key}/metrics/{method}.curve.json"
  params:
  - domains.${key}.expert.hyperparams

table1:
  comment: |-
    Table 1's BCO(alpha) for {domain}: one run per alpha x demo count, named bco-alpha-{domain}@<alpha>-<demos>.
    It reads BCO(0)'s artifacts, so changing alpha reruns only these runs.

report:
  comment: |-
    Tables and figures from every metrics file and the seed sweeps (data/sweeps, written by
    `bco sweep`). Committed in git: reports/results.md, reports/figures/*.png.
  cmd: bco report --data ../data --params ../params.yaml --out-dir ../reports
  outs:
  - ../reports/results.md: {cache: false}
  - ../reports/figures: {cache: false}
  plots:
  - ../reports/plots/by_demos.json: {cache: false, template: scatter, x: demos, y: normalized_score}
  - ../reports/plots/by_interactions.json:
      {cache: false, template: scatter, x: post_demo_interactions, y: normalized_score}
  figures: [../reports/figures/interactions.png, ../reports/figures/demos.png,
    ../reports/figures/bco_alpha.png]
