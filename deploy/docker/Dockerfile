# The three service binaries in one image; deploy/docker-compose.yml starts one container per
# process. Build context: the repository root.
#
#   docker build -f deploy/docker/Dockerfile -t platoltl .
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p automaton-service -p learner -p actor \
 && mkdir /out \
 && cp target/release/automaton-service target/release/learner target/release/actor /out/

FROM debian:bookworm-slim
# A TrueType font, so the learning-curve PNGs carry their labels.
RUN apt-get update \
 && apt-get install -y --no-install-recommends fonts-dejavu-core \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /out/ /usr/local/bin/
COPY learner/configs /opt/platoltl/configs
# zenoh configurations; secure.json5 is the compose cluster's (its certificates mounted at /certs).
COPY deploy/zenoh /opt/platoltl/zenoh
WORKDIR /runs
