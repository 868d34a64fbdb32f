#!/usr/bin/env python3
"""Watches a navchain team's telemetry with nothing but eclipse-zenoh (docs/NETWORK.md).

Connects to an explicit TCP endpoint (multicast scouting off), subscribes to
navchain/<team>/telemetry/**, decodes each sample's JSON and checks it against the schema in
docs/NETWORK.md section 7. Exits 0 once every expected robot sent a valid document, 1 when a
document is invalid or the timeout passes first, 2 on bad arguments. Prints one JSON summary
line on stdout.

    python tests/python/test_telemetry.py --connect tcp/127.0.0.1:7447 --team demo --robots r0,r1

It also runs under pytest when NAVCHAIN_TELEMETRY_ENDPOINT (and NAVCHAIN_TELEMETRY_TEAM,
NAVCHAIN_TELEMETRY_ROBOTS) are set; the Rust test crates/net/tests/python_client.rs starts a
real publisher and runs this file as a script.
"""

import argparse
import json
import os
import queue
import re
import sys
import time
from importlib import metadata

import zenoh

SCHEMA_VERSION = 2
ASSIST_COUNTERS = (
    "asks_sent", "offers_received", "cosigned", "declined", "refused_by_peer", "unanswered",
    "asks_received", "offers_made", "refused_not_seen", "refused_no_observation",
    "refused_rate_limited", "refused_busy", "refused_invalid", "offers_filled",
)
KEY_CHUNK = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
PUBLIC_KEY_HEX = re.compile(r"^[0-9a-f]{64}$")
TELEMETRY_BYTES_MAX = 64 * 1024
# Most samples kept waiting for the consumer; more are dropped (bounded like the Rust side).
QUEUE_CAPACITY = 4096


def is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_document(key, payload, team):
    """Returns (robot, document) for a valid sample, raises ValueError naming what is wrong."""
    prefix = f"navchain/{team}/telemetry/"
    if not key.startswith(prefix):
        raise ValueError(f"{key}: not under {prefix}")
    key_robot = key[len(prefix):]
    if not KEY_CHUNK.match(key_robot):
        raise ValueError(f"{key}: robot chunk {key_robot!r} is not a valid robot id")
    if len(payload) > TELEMETRY_BYTES_MAX:
        raise ValueError(f"{key}: {len(payload)} bytes, above {TELEMETRY_BYTES_MAX}")
    doc = json.loads(payload.decode("utf-8"))
    if not isinstance(doc, dict):
        raise ValueError(f"{key}: JSON is not an object")
    expected = {
        "schema": is_int,
        "team": lambda v: isinstance(v, str),
        "robot": lambda v: isinstance(v, str),
        "public_key": lambda v: isinstance(v, str) and bool(PUBLIC_KEY_HEX.match(v)),
        "position": lambda v: v is None or isinstance(v, dict),
        "landmarks": lambda v: isinstance(v, list),
        "finalized_height": lambda v: is_int(v) and v >= 0,
        "stake": is_number,
        "navigability": is_number,
        "timestamp_ms": lambda v: is_int(v) and v >= 0,
        "assist": lambda v: isinstance(v, dict)
        and set(v) == set(ASSIST_COUNTERS)
        and all(is_int(v[k]) and v[k] >= 0 for k in v),
    }
    for field, ok in expected.items():
        if field not in doc:
            raise ValueError(f"{key}: missing field {field!r}")
        if not ok(doc[field]):
            raise ValueError(f"{key}: field {field!r} has a bad value {doc[field]!r}")
    if doc["schema"] != SCHEMA_VERSION:
        raise ValueError(f"{key}: schema {doc['schema']} (expected {SCHEMA_VERSION})")
    if doc["team"] != team or doc["robot"] != key_robot:
        raise ValueError(f"{key}: document is for {doc['team']}/{doc['robot']}")
    position = doc["position"]
    if position is not None:
        if set(position) != {"x_m", "y_m"} or not all(is_number(position[k]) for k in position):
            raise ValueError(f"{key}: position {position!r} is not {{x_m, y_m}} numbers")
    for landmark in doc["landmarks"]:
        good = (
            isinstance(landmark, dict)
            and is_int(landmark.get("id"))
            and is_number(landmark.get("quality"))
            and 0.0 <= landmark["quality"] <= 1.0
        )
        if not good:
            raise ValueError(f"{key}: landmark {landmark!r} is not {{id, quality in [0,1]}}")
    return key_robot, doc


def open_session(endpoint, mode):
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if mode == "peer":
        # A peer would otherwise listen on every interface; a watcher needs no listener.
        conf.insert_json5("listen/endpoints", "[]")
    return zenoh.open(conf)


def watch(endpoint, team, robots, timeout_s, mode="client"):
    """Returns a summary dict; raises ValueError on an invalid document or a timeout."""
    samples = queue.Queue(maxsize=QUEUE_CAPACITY)

    def on_sample(sample):
        try:
            samples.put_nowait(
                (str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding))
            )
        except queue.Full:
            pass

    seen = {}
    count = 0
    encodings = set()
    with open_session(endpoint, mode) as session:
        subscriber = session.declare_subscriber(f"navchain/{team}/telemetry/**", on_sample)
        deadline = time.monotonic() + timeout_s
        while set(robots) - set(seen):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                missing = sorted(set(robots) - set(seen))
                raise ValueError(f"timeout after {timeout_s}s: no telemetry from {missing}")
            try:
                key, payload, encoding = samples.get(timeout=min(remaining, 0.5))
            except queue.Empty:
                continue
            robot, doc = check_document(key, payload, team)
            encodings.add(encoding)
            seen[robot] = doc
            count += 1
        subscriber.undeclare()
    if not any(e.startswith("application/json") for e in encodings):
        raise ValueError(f"telemetry encodings {sorted(encodings)} lack application/json")
    return {
        "ok": True,
        "samples": count,
        "robots": sorted(seen),
        "finalized_height": {r: d["finalized_height"] for r, d in sorted(seen.items())},
        "encodings": sorted(encodings),
        "zenoh": metadata.version("eclipse-zenoh"),
    }


def test_telemetry_from_env():
    """Under pytest: watch the publisher named by NAVCHAIN_TELEMETRY_* environment variables."""
    endpoint = os.environ.get("NAVCHAIN_TELEMETRY_ENDPOINT")
    if not endpoint:
        import pytest

        pytest.skip("NAVCHAIN_TELEMETRY_ENDPOINT not set (run via crates/net/tests/python_client.rs)")
    team = os.environ.get("NAVCHAIN_TELEMETRY_TEAM", "demo")
    robots = os.environ.get("NAVCHAIN_TELEMETRY_ROBOTS", "r0").split(",")
    summary = watch(endpoint, team, robots, 20.0)
    assert summary["robots"] == sorted(robots)


def test_check_document_rejects_bad_documents():
    """The schema check refuses a document for another robot and one without a public key."""
    good = {
        "schema": 2, "team": "t", "robot": "r1", "public_key": "ab" * 32,
        "position": None, "landmarks": [{"id": 1, "quality": 0.5}],
        "finalized_height": 3, "stake": 1.0, "navigability": 0.0, "timestamp_ms": 5,
        "assist": {name: 0 for name in ASSIST_COUNTERS},
    }
    check_document("navchain/t/telemetry/r1", json.dumps(good).encode(), "t")
    for bad_key, change in [
        ("navchain/t/telemetry/r2", {}),
        ("navchain/t/telemetry/r1", {"public_key": "xyz"}),
        ("navchain/t/telemetry/r1", {"schema": 1}),
        ("navchain/t/telemetry/r1", {"assist": {"asks_sent": 1}}),
        ("navchain/t/telemetry/r1", {"landmarks": [{"id": 1, "quality": 1.5}]}),
    ]:
        try:
            check_document(bad_key, json.dumps({**good, **change}).encode(), "t")
        except ValueError:
            continue
        raise AssertionError(f"accepted {bad_key} {change}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connect", required=True, help="endpoint, e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--team", required=True)
    parser.add_argument("--robots", required=True, help="comma-separated robot ids to wait for")
    parser.add_argument("--timeout", type=float, default=20.0, help="seconds (default 20)")
    parser.add_argument("--mode", choices=["client", "peer"], default="client")
    args = parser.parse_args()
    robots = [r for r in args.robots.split(",") if r]
    if not robots or not all(KEY_CHUNK.match(r) for r in robots):
        parser.error(f"--robots {args.robots!r}: give comma-separated ids from [A-Za-z0-9_.-]")
    test_check_document_rejects_bad_documents()
    try:
        summary = watch(args.connect, args.team, robots, args.timeout, args.mode)
    except (ValueError, UnicodeDecodeError) as err:
        print(json.dumps({"ok": False, "error": str(err)}))
        return 1
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
