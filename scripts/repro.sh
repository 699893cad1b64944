#!/usr/bin/env bash
# `make repro`: the stages of a plain `dvc repro`, in two `dvc repro` processes side by side.
#
# DVC runs one stage at a time in a process, and bco's stages compute on fixed threads, so one
# `dvc repro` keeps one core busy. Two run side by side here, as DVC supports (per-output
# locks; --wait-for-lock for the repository lock each takes while it plans and records a stage):
#   1. the params check and the apart domain's demos, alone;
#   2. the apart domain's other stages in one process, every other domain's in the other, with
#      the apart domain's stages named after it (those that need only its demos, such as bc
#      and evaluate-bc), so that the two processes take about as long as each other
#      (choose as apart the domain whose stages take about as long as all the others').
#      Each process runs its stages one by one (--single-item, each domain in dvc.yaml's order,
#      which is topological): DVC would otherwise take a write lock on the shared stages'
#      outputs that the other process reads. The other process names its domains by a glob each
#      (`*@cartpole`): DVC plans a stage named one by one in a fraction of a second, which adds
#      up to seconds over dozens of them, while the first process waits on its lock;
#   3. a plain `dvc repro`, which runs whatever is left (nothing, normally).
# Same stages, same commands, same bytes as a plain `dvc repro`.
usage="usage: repro.sh [--plan] [DOMAIN [STAGE...]] (DOMAIN apart, default ant; empty: one plain dvc repro; its STAGEs, e.g. bc, beside the other domains)"
set -euo pipefail -o noglob
plan=false
if [ "${1-}" = --plan ]; then plan=true; shift; fi
# --plan prints each step's targets, a line each, and runs nothing.
case "${1-}" in -h | --help) echo "$usage"; exit 0 ;; -*) echo "error: unknown option $1; $usage" >&2; exit 2 ;; esac
apart="${1-ant}"
shift $(($# > 0 ? 1 : 0))
besides=("$@")
stages=$(dvc stage list --names-only)
if [ -n "$apart" ]; then
  shared=$(grep -xE "check-params|(demos|import-demos|import-state-demos)@$apart" <<<"$stages" || true)
  beside=""
  for s in ${besides[@]+"${besides[@]}"}; do
    if ! grep -qxF "$s@$apart" <<<"$stages"; then
      echo "error: no stage $s@$apart in dvc.yaml; $usage" >&2
      exit 2
    fi
    beside+=" $s@$apart"
  done
  chain=$(grep -E "@$apart\$" <<<"$stages" | grep -vxF -f <(printf '%s\n' $shared $beside) || true)
  if [ -n "$chain" ]; then
    # Stages outside any domain (none today) by name, every other domain by its glob.
    lone=$(grep -v @ <<<"$stages" | grep -vxF -f <(printf '%s\n' $shared) || true)
    others=$(grep -E '@' <<<"$stages" | grep -vE "@$apart\$" | sed -E 's/.*@/*@/' | sort -u || true)
    rest=$(printf '%s\n' $lone $others $beside)
    if $plan; then
      printf '%s\n' "alone: $(echo $shared)" "apart: $(echo $chain)" "beside: $(echo $rest)"
    else
      dvc repro $shared
      dvc --wait-for-lock repro --single-item $chain &
      first=$!
      status=0
      if [ -n "$rest" ]; then
        dvc --wait-for-lock repro --single-item --glob $rest || status=$?
      fi
      wait "$first" || status=$?
      [ "$status" -eq 0 ] || exit "$status"
    fi
  fi
fi
if $plan; then echo "last: dvc repro"; else dvc repro; fi
