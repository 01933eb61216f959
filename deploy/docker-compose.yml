# A docker-compose cluster: the automaton service, the learner and two actors, one container
# each, on the compose network. The same topology as deploy/launch.sh, with service names for
# hosts, and secured: every link is TLS with mutual authentication against the cluster's own
# CA, and zenoh access control lets only the learner publish weights, only actors publish
# trajectories and only the automaton service answer its queries (deploy/zenoh/secure.json5).
# From the repository root:
#
#   deploy/docker/make-certs.sh                  # CA and certificates into deploy/docker/certs
#   deploy/docker/build-image.sh                 # platoltl:latest
#   docker compose -f deploy/docker-compose.yml up --abort-on-container-exit   # or docker-compose
#   PLATO_ENV=fallout TRAIN_CONFIG=fallout-cpu.toml MAX_LEN=300 RUN=fallout \
#     docker compose -f deploy/docker-compose.yml up --abort-on-container-exit
#
# `--abort-on-container-exit` stops the actors and the service once the learner has finished.
# The run directory is deploy/../runs/$RUN on the host (RUNS_DIR), the training configs
# learner/configs (CONFIG_DIR), the certificates deploy/docker/certs (CERTS_DIR).
# `docker compose stop` sends SIGTERM: the learner checkpoints before it exits (the grace period
# covers one update); `up` again with RESUME=--resume continues the run.
#
# Batch geometry: the actors' ENVS_PER_ACTOR × 2 and NUM_STEPS must match the training
# configuration's num_envs and num_steps (xyz-cpu.toml: 64 × 256), and MAX_LEN its
# max_episode_length. MIN_ACTORS: actors the first update waits for; BATCH_TIMEOUT: seconds an
# update waits for a silent actor. More actors, without copying services:
#
#   deploy/docker/compose-actors.sh 4 > deploy/docker-compose.actors.yml   # actors 2 and 3
#   MIN_ACTORS=4 ENVS_PER_ACTOR=16 docker compose -f deploy/docker-compose.yml \
#     -f deploy/docker-compose.actors.yml up --abort-on-container-exit
#
# The image: deploy/docker/build-image.sh uses the multi-stage Dockerfile where a registry is
# reachable (then `up --build` works too) and the host's release binaries in a FROM scratch
# image where none is. Works with `docker compose` (v2) and Debian's `docker-compose` 1.29.
# deploy/docker/test-cluster.sh runs it under faults and against a rogue container (CI does);
# deploy/check-compose.py replays its commands as local processes.

x-service: &service
  image: platoltl:latest
  build:
    context: ..
    dockerfile: deploy/docker/Dockerfile
  environment:
    RUST_LOG: ${RUST_LOG:-warn}

# Each container gets the CA and its own role's key and certificate only.
x-actor: &actor
  <<: *service
  restart: on-failure
  depends_on: [learner, automaton]
  volumes:
    - ${CERTS_DIR:-./docker/certs}/ca.pem:/certs/ca.pem:ro
    - ${CERTS_DIR:-./docker/certs}/actor.pem:/certs/self.pem:ro
    - ${CERTS_DIR:-./docker/certs}/actor.key:/certs/self.key:ro

services:
  automaton:
    <<: *service
    restart: on-failure
    volumes:
      - ${CERTS_DIR:-./docker/certs}/ca.pem:/certs/ca.pem:ro
      - ${CERTS_DIR:-./docker/certs}/automaton.pem:/certs/self.pem:ro
      - ${CERTS_DIR:-./docker/certs}/automaton.key:/certs/self.key:ro
    command: >-
      automaton-service serve --config /opt/platoltl/zenoh/secure.json5
      --listen tls/0.0.0.0:7448

  learner:
    <<: *service
    depends_on: [automaton]
    stop_grace_period: 300s
    volumes:
      - ${CERTS_DIR:-./docker/certs}/ca.pem:/certs/ca.pem:ro
      - ${CERTS_DIR:-./docker/certs}/learner.pem:/certs/self.pem:ro
      - ${CERTS_DIR:-./docker/certs}/learner.key:/certs/self.key:ro
      - ${RUNS_DIR:-../runs}:/runs
      - ${CONFIG_DIR:-../learner/configs}:/opt/platoltl/configs:ro
    command: >-
      learner serve --config /opt/platoltl/zenoh/secure.json5
      --listen tls/0.0.0.0:7447 --connect tls/automaton:7448
      --env ${PLATO_ENV:-xyz} --method ${METHOD:-plato} --seed ${SEED:-1}
      --steps ${STEPS:-1000000}
      --train-config /opt/platoltl/configs/${TRAIN_CONFIG:-xyz-cpu.toml}
      --out /runs/${RUN:-compose} --min-actors ${MIN_ACTORS:-2}
      --batch-timeout ${BATCH_TIMEOUT:-120} --quiet ${RESUME:-}

  actor-0:
    <<: *actor
    command: >-
      actor serve --config /opt/platoltl/zenoh/secure.json5
      --connect tls/learner:7447 --connect tls/automaton:7448
      --env ${PLATO_ENV:-xyz} --id 0 --seed ${SEED:-1}
      --num-envs ${ENVS_PER_ACTOR:-32} --num-steps ${NUM_STEPS:-256}
      --max-episode-length ${MAX_LEN:-1000}

  actor-1:
    <<: *actor
    command: >-
      actor serve --config /opt/platoltl/zenoh/secure.json5
      --connect tls/learner:7447 --connect tls/automaton:7448
      --env ${PLATO_ENV:-xyz} --id 1 --seed ${SEED:-1}
      --num-envs ${ENVS_PER_ACTOR:-32} --num-steps ${NUM_STEPS:-256}
      --max-episode-length ${MAX_LEN:-1000}
