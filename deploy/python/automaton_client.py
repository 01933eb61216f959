#!/usr/bin/env python3
"""Query the PlatoLTL automaton service from Python, over zenoh, in JSON.

    python deploy/python/automaton_client.py --connect tcp/127.0.0.1:7447
    python deploy/python/automaton_client.py --connect tls/automaton:7448 --tls deploy/docker/certs

Asks `PREFIX/automaton/ldba` for an automaton, `PREFIX/automaton/sequences` for the
reach-avoid sequences from one of its states, and `PREFIX/automaton/ldba` for a formula with a
syntax error, and prints a short summary of each. Exits 0 only if every reply arrived and had
the documented shape (see deploy/AUTOMATON_API.md), so CI can run it as a check.

Successful replies come with `reply`, errors with `reply_err`; both carry JSON
(encoding application/json): the CLI's output, or {"error": "..."}.
"""

import argparse
import json
import os
import sys
import time

import zenoh


class Failure(Exception):
    """A reply that is missing or does not have the documented shape."""


def open_session(connect, tls=None):
    """Peer mode, multicast scouting off, no listener: the same as the Rust binaries. With
    `tls`, a folder made by deploy/docker/make-certs.sh: mutual TLS with its `client`
    certificate, as a secured cluster requires (connect to tls/HOST:PORT)."""
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", json.dumps(connect))
    if tls:
        for key, name in (("root_ca_certificate", "ca.pem"), ("connect_private_key", "client.key"),
                          ("connect_certificate", "client.pem")):
            config.insert_json5(f"transport/link/tls/{key}", json.dumps(os.path.join(tls, name)))
        config.insert_json5("transport/link/tls/enable_mtls", "true")
    return zenoh.open(config)


def wait_for_service(session, prefix, seconds):
    """Polls the service's liveliness token until it is visible."""
    deadline = time.monotonic() + seconds
    while True:
        for reply in session.liveliness().get(f"{prefix}/automaton", timeout=0.5):
            if reply.ok is not None:
                return
        if time.monotonic() >= deadline:
            raise Failure(f"no automaton service on {prefix}/automaton after {seconds} s")
        time.sleep(0.1)


def query(session, key, request, timeout):
    """Sends one JSON request; returns (True, reply) or (False, error text)."""
    replies = list(
        session.get(
            key,
            payload=json.dumps(request),
            encoding=zenoh.Encoding.APPLICATION_JSON,
            timeout=timeout,
        )
    )
    if not replies:
        raise Failure(f"no reply on {key}: is the service running?")
    reply = replies[0]
    if reply.ok is not None:
        text = reply.ok.payload.to_string()
        try:
            return True, json.loads(text)
        except json.JSONDecodeError as e:
            raise Failure(f"reply on {key} is not JSON: {e}") from e
    err = reply.err
    text = err.payload.to_string()
    if str(err.encoding) != "application/json":
        # zenoh's own errors (e.g. "Timeout") are plain strings, not service replies.
        raise Failure(f"no answer on {key}: {text} ({err.encoding})")
    try:
        body = json.loads(text)
    except json.JSONDecodeError as e:
        raise Failure(f"error reply on {key} is not JSON: {e}") from e
    if not isinstance(body, dict) or not isinstance(body.get("error"), str):
        raise Failure(f'error reply on {key} is not {{"error": "..."}}: {text}')
    return False, body["error"]


def require(body, fields, what):
    missing = [f for f in fields if f not in body]
    if missing:
        raise Failure(f"{what} lacks {', '.join(missing)}")


def show_sequence(seq):
    steps = " ; ".join(f"reach {s['reach']} avoid {s['avoid']}" for s in seq["steps"])
    return f"[{steps}] via states {seq['path']}"


def run(args):
    session = open_session(args.connect, args.tls)
    try:
        wait_for_service(session, args.prefix, args.wait)
        ldba_key = f"{args.prefix}/automaton/ldba"
        seq_key = f"{args.prefix}/automaton/sequences"

        ok, ldba = query(session, ldba_key, {"formula": args.formula, "exclusive": False}, args.timeout)
        if not ok:
            raise Failure(f"the service refused {args.formula!r}: {ldba}")
        require(ldba, ["formula", "atoms", "initial", "states", "edges", "sequences", "stats"], "the LDBA")
        if ldba["formula"] != args.formula or not ldba["states"]:
            raise Failure(f"the LDBA is not for {args.formula!r} or has no states")
        print(
            f"ldba {ldba['formula']!r}: {len(ldba['states'])} states "
            f"({ldba['stats']['live_states']} live), {len(ldba['edges'])} edges, "
            f"{len(ldba['epsilon'])} ε-jumps, initial {ldba['initial']}, "
            f"atoms {[a['name'] for a in ldba['atoms']]}"
        )

        # The sequences from the first live state that is not the initial one, if any.
        live = [s["id"] for s in ldba["states"] if not s["sink"]]
        state = next((q for q in live if q != ldba["initial"]), ldba["initial"])
        ok, seqs = query(session, seq_key, {"formula": args.formula, "exclusive": False, "state": state}, args.timeout)
        if not ok:
            raise Failure(f"sequences from state {state} refused: {seqs}")
        require(seqs, ["formula", "state", "finite", "sequences"], "the sequences")
        if seqs["state"] != state or not seqs["sequences"]:
            raise Failure(f"no sequences from live state {state}")
        print(f"sequences from state {state}: {len(seqs['sequences'])}, first {show_sequence(seqs['sequences'][0])}")

        bad = "F (a & "
        ok, error = query(session, ldba_key, {"formula": bad, "exclusive": False}, args.timeout)
        if ok:
            raise Failure(f"the malformed formula {bad!r} was accepted")
        if "column" not in error:
            raise Failure(f"the error for {bad!r} does not locate the problem: {error}")
        print(f"bad formula {bad!r} -> error:\n{error}")
    finally:
        session.close()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint of the service, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--prefix", default="plato", help="key prefix of the run (default: plato)")
    p.add_argument("--formula", default="F a & G !b", help="the LTL formula to translate")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for a reply")
    p.add_argument("--wait", type=float, default=10.0, help="seconds to wait for the service to appear")
    p.add_argument("--tls", metavar="DIR",
                   help="mutual TLS with DIR/ca.pem, DIR/client.key, DIR/client.pem (deploy/docker/make-certs.sh)")
    args = p.parse_args()
    if not args.connect:
        args.connect = ["tcp/127.0.0.1:7447"]
    try:
        run(args)
    except Failure as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except zenoh.ZError as e:
        print(f"zenoh error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
