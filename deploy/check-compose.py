#!/usr/bin/env python3
"""Runs deploy/docker-compose.yml's services as local processes, without Docker.

Each service's `command` is taken from the compose file, its ${VAR:-default} references are
filled in as compose would, service hostnames become 127.0.0.1 (on free ports), the image's
paths (/runs, /opt/platoltl/configs) become scratch directories, each service gets
deploy/zenoh/secure.json5 with its own certificate (fresh from deploy/docker/make-certs.sh) in
place of the image's /certs, and the binaries come from
BIN_DIR. A tiny training configuration stands in for the paper's, so the check takes seconds:

  1. the cluster trains 2 updates and the learner exits cleanly with a checkpoint;
  2. started again with RESUME=--resume and more steps, it continues the run (4 updates).

    deploy/check-compose.py [BIN_DIR]     # default: target/release
"""

import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMPOSE = os.path.join(ROOT, "deploy", "docker-compose.yml")
TINY = os.path.join(ROOT, "deploy", "tiny-xyz.toml")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def interpolate(text, env):
    """Compose's ${VAR}, ${VAR:-default} and $$."""

    def sub(m):
        name, default = m.group(1), m.group(3)
        value = env.get(name)
        if value is None or (value == "" and m.group(2) == ":-"):
            return default or ""
        return value

    text = re.sub(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?-)([^}]*))?\}", sub, text)
    return text.replace("$$", "$")


def commands(env, ports, paths, zenoh_dir, bin_dir):
    """Each service's argv, rewritten for local processes."""
    with open(COMPOSE) as f:
        spec = yaml.safe_load(f)
    services = spec["services"]
    out = {}
    for name, svc in services.items():
        cmd = interpolate(svc["command"], env)
        for host in services:
            cmd = re.sub(
                rf"(tcp|tls)/{re.escape(host)}:(\d+)", lambda m: f"{m.group(1)}/127.0.0.1:{ports[m.group(2)]}", cmd
            )
        cmd = re.sub(r"(tcp|tls)/0\.0\.0\.0:(\d+)", lambda m: f"{m.group(1)}/127.0.0.1:{ports[m.group(2)]}", cmd)
        for image_path, local in paths.items():
            cmd = cmd.replace(image_path, local)
        # Compose mounts each role's own key as /certs/self.*; locally each role has its config.
        role = "actor" if name.startswith("actor") else name
        cmd = cmd.replace("/opt/platoltl/zenoh/secure.json5", os.path.join(zenoh_dir, f"{role}.json5"))
        argv = shlex.split(cmd)
        argv[0] = os.path.join(bin_dir, argv[0])
        out[name] = argv
    return out


def run_cluster(argvs, logs, timeout):
    """Starts every service, waits for the learner, stops the rest; returns the learner's code."""
    procs = {}
    try:
        for name, argv in argvs.items():
            log = open(os.path.join(logs, f"{name}.log"), "a")
            procs[name] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT)
        return procs["learner"].wait(timeout=timeout)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs.values():
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def updates(run):
    with open(os.path.join(run, "metrics.csv")) as f:
        rows = [l for l in f.read().splitlines()[1:] if l]
    return [int(r.split(",")[0]) for r in rows]


def main():
    bin_dir = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "target", "release"))
    scratch = tempfile.mkdtemp(prefix="plato-compose-")
    configs = os.path.join(scratch, "configs")
    runs = os.path.join(scratch, "runs")
    logs = os.path.join(scratch, "logs")
    for d in (configs, runs, logs):
        os.makedirs(d)
    shutil.copy(TINY, os.path.join(configs, "tiny.toml"))
    ports = {"7447": str(free_port()), "7448": str(free_port())}
    # The secured cluster's TLS material and zenoh configs, with the image's /certs made local.
    certs = os.path.join(scratch, "certs")
    subprocess.run([os.path.join(ROOT, "deploy", "docker", "make-certs.sh"), certs], check=True, stdout=subprocess.DEVNULL)
    zenoh_dir = os.path.join(scratch, "zenoh")
    os.makedirs(zenoh_dir)
    with open(os.path.join(ROOT, "deploy", "zenoh", "secure.json5")) as f:
        secure = f.read()
    for role in ("automaton", "learner", "actor"):
        with open(os.path.join(zenoh_dir, f"{role}.json5"), "w") as f:
            f.write(secure.replace('"/certs/ca.pem"', f'"{certs}/ca.pem"').replace('"/certs/self.', f'"{certs}/{role}.'))
    paths = {"/opt/platoltl/configs": configs, "/runs": runs}
    env = {
        "PLATO_ENV": "xyz",
        "TRAIN_CONFIG": "tiny.toml",
        "ENVS_PER_ACTOR": "4",
        "NUM_STEPS": "32",
        "MAX_LEN": "60",
        "RUN": "check",
    }
    run = os.path.join(runs, "check")

    failures = []
    for stage, steps, resume, expect in (("train", 512, "", 2), ("resume", 1024, "--resume", 4)):
        argvs = commands(dict(env, STEPS=str(steps), RESUME=resume), ports, paths, zenoh_dir, bin_dir)
        started = time.time()
        code = run_cluster(argvs, logs, timeout=300)
        got = updates(run) if os.path.exists(os.path.join(run, "metrics.csv")) else []
        print(f"{stage}: learner exit {code}, updates {got} in {time.time() - started:.1f} s")
        if code != 0:
            failures.append(f"{stage}: the learner exited with {code}")
        if got != list(range(1, expect + 1)):
            failures.append(f"{stage}: metrics.csv has updates {got}, expected 1..{expect}")
        if not os.path.isdir(os.path.join(run, "checkpoint")):
            failures.append(f"{stage}: no checkpoint in {run}")
    if failures:
        print("\n".join(failures), file=sys.stderr)
        print(f"logs in {logs}", file=sys.stderr)
        return 1
    print(f"docker-compose services ran as local processes: ok (scratch {scratch})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
