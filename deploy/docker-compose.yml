# A docker-compose cluster: the automaton service, the learner and two actors, one container
# each, on the compose network. The same topology as deploy/launch.sh, with service names for
# hosts. From the repository root:
#
#   docker compose -f deploy/docker-compose.yml up --build --abort-on-container-exit
#   PLATO_ENV=fallout TRAIN_CONFIG=fallout-cpu.toml MAX_LEN=300 RUN=fallout \
#     docker compose -f deploy/docker-compose.yml up --abort-on-container-exit
#
# `--abort-on-container-exit` stops the actors and the service once the learner has finished.
# The run directory is deploy/../runs/$RUN on the host. `docker compose stop` sends SIGTERM: the
# learner checkpoints before it exits (the grace period covers one update); `up` again with
# RESUME=--resume continues the run.
#
# Batch geometry: the actors' ENVS_PER_ACTOR × 2 and NUM_STEPS must match the training
# configuration's num_envs and num_steps (xyz-cpu.toml: 64 × 256), and MAX_LEN its
# max_episode_length. More actors: copy actor-1 with the next --id, and raise --min-actors.
#
# deploy/check-compose.py runs these very commands as local processes (CI does).

x-image: &image
  image: platoltl:latest
  build:
    context: ..
    dockerfile: deploy/docker/Dockerfile

x-actor: &actor
  <<: *image
  restart: on-failure
  depends_on: [learner, automaton]

services:
  automaton:
    <<: *image
    restart: on-failure
    command: >-
      automaton-service serve --listen tcp/0.0.0.0:7448

  learner:
    <<: *image
    depends_on: [automaton]
    stop_grace_period: 300s
    volumes:
      - ../runs:/runs
    command: >-
      learner serve --listen tcp/0.0.0.0:7447 --connect tcp/automaton:7448
      --env ${PLATO_ENV:-xyz} --method ${METHOD:-plato} --seed ${SEED:-1}
      --steps ${STEPS:-1000000}
      --train-config /opt/platoltl/configs/${TRAIN_CONFIG:-xyz-cpu.toml}
      --out /runs/${RUN:-compose} --min-actors 2 --quiet ${RESUME:-}

  actor-0:
    <<: *actor
    command: >-
      actor serve --connect tcp/learner:7447 --connect tcp/automaton:7448
      --env ${PLATO_ENV:-xyz} --id 0 --seed ${SEED:-1}
      --num-envs ${ENVS_PER_ACTOR:-32} --num-steps ${NUM_STEPS:-256}
      --max-episode-length ${MAX_LEN:-1000}

  actor-1:
    <<: *actor
    command: >-
      actor serve --connect tcp/learner:7447 --connect tcp/automaton:7448
      --env ${PLATO_ENV:-xyz} --id 1 --seed ${SEED:-1}
      --num-envs ${ENVS_PER_ACTOR:-32} --num-steps ${NUM_STEPS:-256}
      --max-episode-length ${MAX_LEN:-1000}
