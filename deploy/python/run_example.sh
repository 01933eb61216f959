#!/usr/bin/env bash
# Runs the Python example against a freshly started automaton service, as CI does.
#
#   deploy/python/run_example.sh [--tls] [PATH_TO_AUTOMATON_SERVICE]   (default: target/release/automaton-service)
#
# --tls: the service as a secured cluster runs it (deploy/zenoh/secure.json5: mutual
# TLS, access control) with certificates made by deploy/docker/make-certs.sh, and the client
# with the `client` certificate.
# Builds nothing: build the binary first (cargo build --release -p automaton-service).
# Uses the virtual environment $VENV (default deploy/python/.venv, created if missing) and
# installs deploy/python/requirements.txt into it. Starts `serve` on a free port of 127.0.0.1,
# runs automaton_client.py (which waits for the service's liveliness token), stops the service
# with SIGTERM, and exits with the example's status (or 1 if the service did not exit cleanly).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
tls=0
if [ "${1:-}" = --tls ]; then tls=1; shift; fi
bin=${1:-$root/target/release/automaton-service}
venv=${VENV:-$here/.venv}
python=${PYTHON:-python3}

if [ ! -x "$bin" ]; then
    echo "error: $bin is not an executable; build it with: cargo build --release -p automaton-service" >&2
    exit 2
fi
if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"

port=$("$venv/bin/python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1]); s.close()')
log=$(mktemp)
scratch=$(mktemp -d)
proto=tcp client_args=()
serve_args=()
if [ $tls = 1 ]; then
    # The secured configuration with its /certs made local.
    "$root/deploy/docker/make-certs.sh" "$scratch/certs" >/dev/null
    sed -e "s|\"/certs/ca.pem\"|\"$scratch/certs/ca.pem\"|" -e "s|\"/certs/self\.|\"$scratch/certs/automaton.|" \
        "$root/deploy/zenoh/secure.json5" >"$scratch/automaton.json5"
    proto=tls client_args=(--tls "$scratch/certs")
    serve_args=(--config "$scratch/automaton.json5")
fi
"$bin" serve "${serve_args[@]}" --listen "$proto/127.0.0.1:$port" 2>"$log" &
pid=$!
cleanup() {
    if kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    fi
    rm -rf "$log" "$scratch"
}
trap cleanup EXIT

# Give a service that cannot start (e.g. the port was taken meanwhile) a moment to say so.
sleep 0.5
if ! kill -0 "$pid" 2>/dev/null; then
    echo "error: the automaton service did not start:" >&2
    cat "$log" >&2
    exit 1
fi

status=0
"$venv/bin/python" "$here/automaton_client.py" --connect "$proto/127.0.0.1:$port" "${client_args[@]}" --wait 20 || status=$?

kill -TERM "$pid"
service_status=0
wait "$pid" || service_status=$?
if [ "$service_status" -ne 0 ]; then
    echo "error: the automaton service exited with status $service_status on SIGTERM:" >&2
    cat "$log" >&2
    [ "$status" -ne 0 ] || status=1
elif [ "$status" -ne 0 ]; then
    echo "service log:" >&2
    cat "$log" >&2
fi
exit "$status"
