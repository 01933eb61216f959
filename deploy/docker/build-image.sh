#!/usr/bin/env bash
# Builds the image platoltl:latest that deploy/docker-compose.yml runs.
#
#   deploy/docker/build-image.sh [--registry | --local] [--bin DIR] [--tag TAG]
#
# --registry: the multi-stage deploy/docker/Dockerfile (rust:1.95-bookworm builds the
#   binaries, debian:bookworm-slim runs them); needs a reachable image registry.
# --local: no registry needed. The host's release binaries (DIR, default target/release;
#   built with `cargo build --release` if missing) go into a `FROM scratch` image with the
#   libraries they link (found by ldd), a TrueType font for the plots, and the configs.
#   The binaries then run on the host's own C library, so the image runs on any Docker host of
#   the same architecture.
# Without either flag: --registry if debian:bookworm-slim can be pulled, --local otherwise.
set -euo pipefail

mode="" bin="" tag=platoltl:latest
while [ $# -gt 0 ]; do
  case "$1" in
    --registry) mode=registry; shift ;;
    --local) mode=local; shift ;;
    --bin) bin=$2; shift 2 ;;
    --tag) tag=$2; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "build-image.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
root=$(cd "$(dirname "$0")/../.." && pwd)
docker info >/dev/null 2>&1 || { echo "build-image.sh: no Docker engine answers (start dockerd)" >&2; exit 2; }

if [ -z "$mode" ]; then
  if timeout 30 docker pull -q debian:bookworm-slim >/dev/null 2>&1; then mode=registry; else mode=local; fi
  echo "build-image.sh: registry $( [ $mode = registry ] && echo reachable || echo not reachable): --$mode"
fi

if [ "$mode" = registry ]; then
  exec docker build -f "$root/deploy/docker/Dockerfile" -t "$tag" "$root"
fi

bin=${bin:-$root/target/release}
binaries=(automaton-service learner actor)
for b in "${binaries[@]}"; do
  if [ ! -x "$bin/$b" ]; then
    [ "$bin" = "$root/target/release" ] || { echo "build-image.sh: $bin/$b is missing" >&2; exit 2; }
    (cd "$root" && cargo build --release -p automaton-service -p learner -p actor)
    break
  fi
done

ctx=$(mktemp -d)
trap 'rm -rf "$ctx"' EXIT
rootfs=$ctx/rootfs
mkdir -p "$rootfs/usr/local/bin" "$rootfs/opt/platoltl/configs" "$rootfs/opt/platoltl/zenoh" \
  "$rootfs/runs" "$rootfs/tmp" "$rootfs/etc"
for b in "${binaries[@]}"; do
  # The release profile keeps debug info for profiling; the image does not need it.
  if command -v strip >/dev/null; then
    strip --strip-debug -o "$rootfs/usr/local/bin/$b" "$bin/$b"
  else
    cp "$bin/$b" "$rootfs/usr/local/bin/"
  fi
done
# Every library the binaries link, at the path the loader looks for it.
for b in "${binaries[@]}"; do
  ldd "$bin/$b" | awk '/=> \//{print $3} /^\s*\/[^ ]+ \(/{print $1}'
done | sort -u | while read -r lib; do
  mkdir -p "$rootfs$(dirname "$lib")"
  cp -L "$lib" "$rootfs$lib"
done
# The loader's canonical path, where the binaries' interpreter names it through a link.
if [ -e /lib64/ld-linux-x86-64.so.2 ] && [ ! -e "$rootfs/lib64/ld-linux-x86-64.so.2" ]; then
  mkdir -p "$rootfs/lib64" && cp -L /lib64/ld-linux-x86-64.so.2 "$rootfs/lib64/"
fi
font=""
for f in /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf /usr/share/fonts/dejavu/DejaVuSans.ttf \
  /usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf; do
  [ -f "$f" ] && { font=$f; break; }
done
if [ -n "$font" ]; then
  mkdir -p "$rootfs/usr/share/fonts/truetype/dejavu"
  cp "$font" "$rootfs/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"
else
  echo "build-image.sh: no TrueType font on this host (apt-get install fonts-dejavu-core): plots will have no labels" >&2
fi
cp "$root"/learner/configs/*.toml "$rootfs/opt/platoltl/configs/"
cp -r "$root"/deploy/zenoh/. "$rootfs/opt/platoltl/zenoh/"
echo "nobody:x:65534:65534::/runs:/bin/false" >"$rootfs/etc/passwd"
chmod 1777 "$rootfs/tmp"
chmod 0777 "$rootfs/runs"
cat >"$ctx/Dockerfile" <<'EOF'
FROM scratch
COPY rootfs/ /
ENV PATH=/usr/local/bin
WORKDIR /runs
EOF
docker build -q -t "$tag" "$ctx"
echo "build-image.sh: built $tag from $bin ($(du -sh "$rootfs" | cut -f1))"
