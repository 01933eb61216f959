#!/usr/bin/env bash
# The docker-compose cluster under faults, on the real compose network (CI runs it):
#
#   deploy/docker/test-cluster.sh [--bin DIR] [--rebuild] [--compose "docker compose"|docker-compose]
#
#   1. a short run to completion (final weights written);
#   2. `docker kill` an actor mid-run: training goes on with the others; restarted, it rejoins;
#   3. partition: an actor disconnected from the network for 20 s, then reconnected: it rejoins
#      and its batches are accepted again; what it collected on old weights is counted stale
#      and not trained on;
#   4. `docker kill` the learner, then `up` with RESUME=--resume: it resumes at the checkpoint's
#      version and the actors follow the new weights;
#   5. the automaton service restarted mid-run: the actors recover;
#   6. rogue containers on the compose network: one without credentials (plain tcp), one with
#      certificates of another CA, publish trajectories as actors and query the automaton
#      service; and a holder of the cluster's `client` certificate posing as an actor. Nothing
#      of theirs is accepted or answered (the learner never sees them: no batch, no refusal)
#      and the run goes on, while the client's own query is answered.
#
# Every wait is bounded. Each case prints its figures (seconds from the fault's end until the
# next accepted batch; batches accepted, stale and refused per actor, from learner-stats.json)
# and PASS or FAIL; the last line is `N passed, M failed`. The image is built from the host's
# release binaries (DIR, default target/release) unless platoltl:latest exists (--rebuild
# rebuilds it). Needs a running Docker engine, docker compose v2 or docker-compose 1.29 (v2 where
# both are installed, unless --compose names one), python3.
set -uo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$root/target/release rebuild=0 compose=()
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin=$2; shift 2 ;;
    --compose) read -ra compose <<<"$2"; shift 2 ;;
    --rebuild) rebuild=1; shift ;;
    *) echo "test-cluster.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
docker info >/dev/null 2>&1 || { echo "test-cluster.sh: no Docker engine answers (start dockerd)" >&2; exit 2; }
if [ ${#compose[@]} = 0 ]; then
  if docker compose version >/dev/null 2>&1; then compose=(docker compose); else compose=(docker-compose); fi
fi
"${compose[@]}" version >/dev/null 2>&1 || { echo "test-cluster.sh: '${compose[*]}' does not run" >&2; exit 2; }
echo "compose: ${compose[*]} ($("${compose[@]}" version --short 2>/dev/null || "${compose[@]}" version | head -1))"
if [ $rebuild = 1 ] || ! docker image inspect platoltl:latest >/dev/null 2>&1; then
  "$root/deploy/docker/build-image.sh" --local --bin "$bin" || exit 2
fi

scratch=$(mktemp -d /tmp/plato-cluster.XXXXXX)
project=platotest$$
export COMPOSE_PROJECT_NAME=$project RUNS_DIR=$scratch/runs CONFIG_DIR=$scratch/configs CERTS_DIR=$scratch/certs
mkdir -p "$RUNS_DIR" "$CONFIG_DIR"
# The cluster's CA and certificates, and a rogue's: the same names signed by another CA.
"$root/deploy/docker/make-certs.sh" "$CERTS_DIR" >/dev/null || exit 2
"$root/deploy/docker/make-certs.sh" "$scratch/rogue-certs" >/dev/null || exit 2
# A tiny XYZ configuration: updates take well under a second, so faults land mid-run.
cp "$root/deploy/tiny-xyz.toml" "$CONFIG_DIR/tiny.toml"
"$root/deploy/docker/compose-actors.sh" 3 >"$scratch/actors.yml"
export PLATO_ENV=xyz TRAIN_CONFIG=tiny.toml NUM_STEPS=32 MAX_LEN=60 BATCH_TIMEOUT=15 RUST_LOG=info
files=(-f "$root/deploy/docker-compose.yml" -f "$scratch/actors.yml")
dc() { "${compose[@]}" "${files[@]}" "$@"; }
net=${project}_default

passed=0 failed=0
cleanup() {
  dc down -v --remove-orphans >/dev/null 2>&1
  rm -rf "$scratch" 2>/dev/null || true
}
trap cleanup EXIT

# A field of learner-stats.json: `stat_of RUN updates`, `stat_of RUN senders.1.accepted`.
stat_of() {
  python3 - "$RUNS_DIR/$1/learner-stats.json" "$2" <<'PY' 2>/dev/null || echo 0
import json, sys
v = json.load(open(sys.argv[1]))
for k in sys.argv[2].split("."):
    v = v.get(k, 0) if isinstance(v, dict) else 0
print(v if isinstance(v, int) else 0)
PY
}
per_actor() {
  python3 - "$RUNS_DIR/$1/learner-stats.json" <<'PY' 2>/dev/null
import json, sys
s = json.load(open(sys.argv[1]))
rows = [f"actor {k}: {v.get('accepted', 0)} accepted, {v.get('stale', 0)} stale, {v.get('rejected', 0)} refused"
        for k, v in sorted(s.get("senders", {}).items())]
print("; ".join(rows) + f" (updates {s.get('updates', 0)}, version {s.get('version', 0)})")
PY
}
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
# wait_until SECONDS CMD…: polls CMD every 0.2 s; prints the seconds it took, or fails.
wait_until() {
  local limit=$1 start; start=$(now); shift
  while ! "$@"; do
    awk -v a="$start" -v b="$(now)" -v l="$limit" 'BEGIN { exit !(b - a >= l) }' && return 1
    sleep 0.2
  done
  since "$start"
}
ge() { [ "$(stat_of "$1" "$2")" -ge "$3" ]; }
result() {
  if [ "$1" = ok ]; then passed=$((passed + 1)); echo "PASS case $2"; else failed=$((failed + 1)); echo "FAIL case $2: $3"; dc logs --no-color --tail 8 >&2 || true; fi
}

echo "== case 1: a short run to completion"
(
  export RUN=short STEPS=1920 MIN_ACTORS=2 ENVS_PER_ACTOR=6
  "${compose[@]}" -f "$root/deploy/docker-compose.yml" up -d automaton learner actor-0 actor-1 >/dev/null 2>&1 || exit 1
  learner=$("${compose[@]}" -f "$root/deploy/docker-compose.yml" ps -q learner)
  code=$(timeout 240 docker wait "$learner") || exit 1
  "${compose[@]}" -f "$root/deploy/docker-compose.yml" down >/dev/null 2>&1
  [ "$code" = 0 ] && [ -s "$RUNS_DIR/short/final.safetensors" ] && echo "  learner exit $code, $(per_actor short)"
) && result ok 1 || result fail 1 "the learner did not finish with final weights within 240 s"

export RUN=faults STEPS=100000000 MIN_ACTORS=3 ENVS_PER_ACTOR=4
dc up -d >/dev/null 2>&1
if ! wait_until 180 ge faults updates 6 >/dev/null; then
  echo "the cluster did not start training within 180 s" >&2
fi

echo "== case 2: kill an actor mid-run"
(
  before=$(stat_of faults updates)
  docker kill "$(dc ps -q actor-2)" >/dev/null || exit 1
  a0=$(stat_of faults senders.0.accepted)
  t=$(wait_until 60 ge faults senders.0.accepted $((a0 + 5))) || { echo "  no progress without actor 2"; exit 1; }
  echo "  without actor 2: 5 more batches of actor 0 in ${t}s (updates $before → $(stat_of faults updates))"
  a2=$(stat_of faults senders.2.accepted)
  dc start actor-2 >/dev/null 2>&1 || exit 1
  t=$(wait_until 90 ge faults senders.2.accepted $((a2 + 1))) || { echo "  actor 2 did not rejoin"; exit 1; }
  echo "  restarted actor 2: its next batch accepted after ${t}s; $(per_actor faults)"
) && result ok 2 || result fail 2 "training stopped, or the actor did not rejoin"

echo "== case 3: partition an actor for 20 s"
(
  c1=$(dc ps -q actor-1)
  s1=$(stat_of faults senders.1.stale)
  docker network disconnect "$net" "$c1" || exit 1
  a0=$(stat_of faults senders.0.accepted)
  a1=$(stat_of faults senders.1.accepted)
  cut=$(now)
  # The learner waits for the cut-off actor until its zenoh lease lapses or the batch timeout.
  t0=$(wait_until 20 ge faults senders.0.accepted $((a0 + 2))) || t0=">20"
  sleep "$(awk -v a="$cut" -v b="$(now)" 'BEGIN { d = 20 - (b - a); print (d > 0 ? d : 0) }')"
  a0b=$(stat_of faults senders.0.accepted)
  a1b=$(stat_of faults senders.1.accepted)
  docker network connect "$net" "$c1" || exit 1
  t=$(wait_until 120 ge faults senders.1.accepted $((a1b + 1))) || { echo "  actor 1 did not rejoin"; exit 1; }
  echo "  during the 20 s: actor 0 $a0 → $a0b accepted (training went on ${t0}s after the cut), actor 1 (cut off) $a1 → $a1b;"
  echo "  actor 1's next batch accepted ${t}s after reconnecting; its stale batches dropped: $(( $(stat_of faults senders.1.stale) - s1 ));"
  echo "  $(per_actor faults)"
  # The others go on, and at most the batch in flight at the cut gets through from actor 1.
  [ "$a0b" -gt "$a0" ] && [ "$a1b" -le $((a1 + 1)) ]
) && result ok 3 || result fail 3 "the others stopped during the partition, or the actor did not rejoin"

echo "== case 4: kill the learner, resume it"
(
  docker kill "$(dc ps -q learner)" >/dev/null || exit 1
  ckpt=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["version"])' "$RUNS_DIR/faults/checkpoint/state.json") || exit 1
  a=(); for i in 0 1 2; do a[$i]=$(stat_of faults senders.$i.accepted); done
  RESUME=--resume dc up -d learner >/dev/null 2>&1 || exit 1
  t=$(wait_until 120 ge faults version $((ckpt + 3))) || { echo "  no updates after the resume"; exit 1; }
  resumed=$(dc logs --no-color learner 2>/dev/null | sed 's/\x1b\[[0-9;]*m//g' | grep -o 'resuming from checkpoint.*' | tail -1)
  echo "  checkpoint version $ckpt; $resumed; at version $((ckpt + 3)) ${t}s after up"
  for i in 0 1 2; do
    wait_until 60 ge faults senders.$i.accepted $((a[i] + 3)) >/dev/null || { echo "  actor $i did not follow"; exit 1; }
  done
  echo "  every actor's batches on the resumed weights accepted; $(per_actor faults)"
  echo "$resumed" | grep -q "version=$ckpt"
) && result ok 4 || result fail 4 "the learner did not resume at its checkpoint, or the actors did not follow"

echo "== case 5: restart the automaton service mid-run"
(
  a=(); for i in 0 1 2; do a[$i]=$(stat_of faults senders.$i.accepted); done
  dc restart automaton >/dev/null 2>&1 || exit 1
  for i in 0 1 2; do
    t=$(wait_until 90 ge faults senders.$i.accepted $((a[i] + 2))) || { echo "  actor $i did not recover"; exit 1; }
    echo "  actor $i: 2 more batches accepted ${t}s after the restart"
  done
) && result ok 5 || result fail 5 "an actor did not recover from the automaton service's restart"

# The tcp ports a service's container listens on (its network namespace, read from the host),
# less Docker's embedded DNS resolver on 127.0.0.11 (0B00007F).
listening() {
  local pid; pid=$(docker inspect -f '{{.State.Pid}}' "$(dc ps -q "$1")") || return 1
  cat "/proc/$pid/net/tcp" "/proc/$pid/net/tcp6" 2>/dev/null \
    | awk '$4 == "0A" && $2 !~ /^0B00007F:/ { n = split($2, a, ":"); print a[n] }' \
    | while read -r hex; do printf '%d\n' "0x$hex"; done | sort -un | tr '\n' ' '
}

echo "== case 6: rogue containers on the cluster's network"
(
  # Only the TLS listeners: a plain one would be a way in that carries no certificate.
  for svc in learner:7447 automaton:7448 actor-0:; do
    got=$(listening "${svc%%:*}") || { echo "  cannot inspect ${svc%%:*}"; exit 1; }
    want=${svc##*:}
    [ "$(echo $got)" = "$want" ] || { echo "  ${svc%%:*} listens on tcp ports [$got], expected [$want]"; exit 1; }
  done
  echo "  listeners: learner tcp 7447 (tls), automaton 7448 (tls), actors none"
  updates0=$(stat_of faults updates) refused0=$(stat_of faults rejected)
  actor_args="--env xyz --num-envs 4 --num-steps 32 --max-episode-length 60"
  # The mounts that give a container ROLE's key and certificate from DIR, as compose does.
  mounts() { echo "-v $1/ca.pem:/certs/ca.pem:ro -v $1/$2.pem:/certs/self.pem:ro -v $1/$2.key:/certs/self.key:ro"; }
  rogues=()
  # No credentials: plain tcp to the TLS listeners.
  rogues+=("$(docker run -d --network "$net" platoltl:latest actor serve \
    --connect tcp/learner:7447 --connect tcp/automaton:7448 --id 7 $actor_args)")
  # Certificates of another CA, with the actors' common name.
  rogues+=("$(docker run -d --network "$net" $(mounts "$scratch/rogue-certs" actor) platoltl:latest actor serve \
    --config /opt/platoltl/zenoh/secure.json5 --connect tls/learner:7447 --connect tls/automaton:7448 --id 8 $actor_args)")
  # The cluster's client certificate, posing as an actor: access control drops its token and batches.
  rogues+=("$(docker run -d --network "$net" $(mounts "$CERTS_DIR" client) platoltl:latest actor serve \
    --config /opt/platoltl/zenoh/secure.json5 --connect tls/learner:7447 --connect tls/automaton:7448 --id 6 $actor_args)")
  q() { docker run --rm --network "$net" "$@" 2>&1; }
  plain=$(q platoltl:latest automaton-service query --connect tcp/automaton:7448 --timeout 5 'F a') && { echo "  answered without credentials: $plain"; exit 1; }
  foreign=$(q $(mounts "$scratch/rogue-certs" client) platoltl:latest automaton-service query \
    --config /opt/platoltl/zenoh/secure.json5 --connect tls/automaton:7448 --timeout 5 'F a') \
    && { echo "  answered a foreign CA's client: $foreign"; exit 1; }
  echo "  rogue queries unanswered: plain tcp: $(echo "$plain" | tail -1); foreign CA: $(echo "$foreign" | tail -1)"
  answer=$(q $(mounts "$CERTS_DIR" client) platoltl:latest automaton-service query \
    --config /opt/platoltl/zenoh/secure.json5 --connect tls/automaton:7448 --timeout 10 'F a') \
    || { echo "  the cluster's client got no answer: $answer"; exit 1; }
  echo "  the cluster's client is answered ($(echo "$answer" | grep -c '"') JSON lines)"
  sleep 15
  # The client-certificate impostor did connect (its TLS is valid): what it saw.
  echo "  impostor with the client certificate, last log line: $(docker logs "${rogues[2]}" 2>&1 | tail -1 | sed 's/\x1b\[[0-9;]*m//g' | cut -c1-160)"
  for r in "${rogues[@]}"; do docker rm -f "$r" >/dev/null; done
  for id in 6 7 8; do
    [ "$(stat_of faults senders.$id.accepted)" = 0 ] && [ "$(stat_of faults senders.$id.rejected)" = 0 ] \
      || { echo "  rogue actor $id reached the learner: $(per_actor faults)"; exit 1; }
  done
  echo "  after 15 s of rogue actors 6, 7, 8: none of their batches seen (refusals $refused0 → $(stat_of faults rejected)); updates $updates0 → $(stat_of faults updates)"
  [ "$(stat_of faults rejected)" = "$refused0" ] && [ "$(stat_of faults updates)" -gt $((updates0 + 5)) ]
) && result ok 6 || result fail 6 "a rogue was accepted or answered, or the run stopped"

echo "$passed passed, $failed failed"
[ "$failed" = 0 ]
