#!/usr/bin/env bash
# Multi-process local run: the automaton service, the learner and K actors as separate
# processes on loopback, stopped together.
#
#   deploy/launch.sh --env xyz --method plato --actors 2 --out runs/xyz-mp [--steps N]
#                    [--train-config FILE] [--seed S] [--port P] [--resume] [--bin DIR]
#
# Endpoints: the learner listens on tcp/127.0.0.1:P, the automaton service on P+1; actors
# connect to both (deploy/zenoh/*.json5 describe the same topology for the default port).
# Ctrl-C (or SIGTERM) stops everything: the learner checkpoints first. Logs go to OUT/logs/.
set -euo pipefail

env=xyz method=plato actors=2 out="" steps="" config="" seed=0 port=7447 resume="" bin=""
envs="" num_steps=""
while [ $# -gt 0 ]; do
  case "$1" in
    --env) env=$2; shift 2 ;;
    --method) method=$2; shift 2 ;;
    --actors) actors=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --train-config) config=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --port) port=$2; shift 2 ;;
    --resume) resume=--resume; shift ;;
    --bin) bin=$2; shift 2 ;;
    --num-envs) envs=$2; shift 2 ;;
    --num-steps) num_steps=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
[ -n "$out" ] || { echo "--out is required" >&2; exit 2; }
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${bin:-$root/target/release}
for b in automaton-service learner actor; do
  [ -x "$bin/$b" ] || { echo "$bin/$b not built: cargo build --release" >&2; exit 2; }
done
mkdir -p "$out/logs"

# The actors' batch geometry follows the learner's configuration.
cfg=${config:-$root/learner/configs/$env.toml}
total_envs=${envs:-$(sed -n 's/^num_envs *= *//p' "$cfg" | head -1)}
num_steps=${num_steps:-$(sed -n 's/^num_steps *= *//p' "$cfg" | head -1)}
max_len=$(sed -n 's/^max_episode_length *= *//p' "$cfg" | head -1)

learner_ep=tcp/127.0.0.1:$port
automaton_ep=tcp/127.0.0.1:$((port + 1))
pids=()
stop() {
  trap - INT TERM EXIT
  # The learner first, so it checkpoints while actors still run; then the rest.
  [ -n "${learner_pid:-}" ] && kill -TERM "$learner_pid" 2>/dev/null && wait "$learner_pid" 2>/dev/null || true
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap stop INT TERM EXIT

"$bin/automaton-service" serve --listen "$automaton_ep" >"$out/logs/automaton.log" 2>&1 &
pids+=($!)

args=(serve --listen "$learner_ep" --connect "$automaton_ep" --env "$env" --method "$method"
      --seed "$seed" --out "$out" --min-actors "$actors" --quiet)
[ -n "$steps" ] && args+=(--steps "$steps")
[ -n "$config" ] && args+=(--train-config "$config")
[ -n "$resume" ] && args+=("$resume")
"$bin/learner" "${args[@]}" >"$out/logs/learner.log" 2>&1 &
learner_pid=$!

# A [curriculum] table in the training configuration is the actors' to follow.
actor_curriculum=()
[ -n "$config" ] && grep -q '^\[curriculum' "$config" && actor_curriculum=(--curriculum "$config")

for ((a = 0; a < actors; a++)); do
  share=$(( total_envs / actors + (a < total_envs % actors ? 1 : 0) ))
  "$bin/actor" serve --connect "$learner_ep" --connect "$automaton_ep" --env "$env" --id "$a" \
    --num-envs "$share" --num-steps "$num_steps" --seed "$seed" --max-episode-length "$max_len" \
    "${actor_curriculum[@]}" >"$out/logs/actor-$a.log" 2>&1 &
  pids+=($!)
done

echo "automaton service on $automaton_ep, learner on $learner_ep, $actors actors; logs in $out/logs"
status=0
wait "$learner_pid" || status=$?
learner_pid=""
stop
tail -n 1 "$out/logs/learner.log" || true
exit "$status"
