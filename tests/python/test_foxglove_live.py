#!/usr/bin/env python3
"""Checks `navchain sim --live` as Foxglove would see it, with PyPI `websockets` (no navchain code).

Usage: test_foxglove_live.py --url ws://127.0.0.1:PORT --schemas tests/foxglove_schemas --robots N

What it proves (docs/VIEWING.md, "The live protocol"; Foxglove ws-protocol v1):
- a handshake that does not offer the subprotocol `foxglove.websocket.v1` is refused (HTTP 400);
- a handshake that offers it gets it selected;
- the first text frame is `serverInfo` (name, capabilities list), the next `advertise` lists
  every channel of run.mcap's Foxglove set, each with encoding `json`, schema encoding
  `jsonschema`, and for `foxglove.*` schemas exactly Foxglove's published JSON schema;
- after `subscribe` to /scene/world, /scene/robots, /tf and /log, binary frames arrive with
  opcode 0x01, one of the subscription ids, and a u64 time equal to the payload's
  `{sec, nsec}` timestamps; every payload validates against its published schema (PyPI
  `jsonschema`); the world comes first (latched) with landmarks; the robot scene has every
  robot; at least three transforms of every robot arrive, their times going forward; nothing arrives for a channel not
  subscribed;
- a bad client message gets a `status` frame back, and the connection stays up.

Exit status 0 and a last stdout line `{"ok": true, ...}` when all holds; else exit 1 with the
first failed check on stderr.
"""

import argparse
import json
import os
import struct
import sys
import time

import jsonschema
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.websocket.v1"
EXPECTED = {
    "/scene/world": "foxglove.SceneUpdate",
    "/scene/robots": "foxglove.SceneUpdate",
    "/scene/links": "foxglove.SceneUpdate",
    "/scene/routes": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransforms",
    "/log": "foxglove.Log",
    "/plot/stakes": "navchain.Stakes",
    "/plot/navigability": "navchain.Navigability",
    "/plot/success": "navchain.Success",
}
FILES = {
    "foxglove.SceneUpdate": "SceneUpdate.json",
    "foxglove.FrameTransforms": "FrameTransforms.json",
    "foxglove.Log": "Log.json",
}
SUBSCRIBE = ["/scene/world", "/scene/robots", "/tf", "/log"]


class CheckFailed(Exception):
    pass


def check(condition, message):
    if not condition:
        raise CheckFailed(message)


def stamps(payload):
    """Every {sec, nsec} timestamp in a payload, as ns."""
    found = []
    items = [payload] + payload.get("entities", []) + payload.get("transforms", [])
    for item in items:
        if "timestamp" in item:
            found.append(item["timestamp"]["sec"] * 1_000_000_000 + item["timestamp"]["nsec"])
    return found


def run(url, schemas_dir, robots, timeout):
    published = {}
    for name, file_name in FILES.items():
        with open(os.path.join(schemas_dir, file_name), "r", encoding="utf-8") as handle:
            schema = json.load(handle)
        published[name] = (schema, jsonschema.validators.validator_for(schema)(schema))

    try:
        with connect(url, open_timeout=10):
            raise CheckFailed("a handshake without the subprotocol was accepted")
    except InvalidStatus as refused:
        check(refused.response.status_code == 400, f"refused with {refused.response.status_code}")

    deadline = time.monotonic() + timeout
    with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=10, max_size=2**26) as ws:
        check(ws.subprotocol == SUBPROTOCOL, f"subprotocol {ws.subprotocol!r}")
        info = json.loads(ws.recv(timeout=10))
        check(info.get("op") == "serverInfo", f"first frame op {info.get('op')!r}")
        check(isinstance(info.get("name"), str) and info["name"], "serverInfo name")
        check(isinstance(info.get("capabilities"), list), "serverInfo capabilities")
        advertise = json.loads(ws.recv(timeout=10))
        check(advertise.get("op") == "advertise", f"second frame op {advertise.get('op')!r}")
        channels = {c["topic"]: c for c in advertise["channels"]}
        check(set(channels) == set(EXPECTED), f"advertised {sorted(channels)}")
        for topic, channel in channels.items():
            check(channel["schemaName"] == EXPECTED[topic], f"{topic}: schema {channel['schemaName']}")
            check(channel["encoding"] == "json", f"{topic}: encoding {channel['encoding']}")
            check(channel.get("schemaEncoding") == "jsonschema", f"{topic}: schemaEncoding")
            check(isinstance(channel["id"], int), f"{topic}: id")
            if channel["schemaName"] in published:
                check(
                    json.loads(channel["schema"]) == published[channel["schemaName"]][0],
                    f"{topic}: advertised schema is not Foxglove's published one",
                )

        ws.send("not json")
        reply = json.loads(ws.recv(timeout=10))
        check(reply.get("op") == "status" and reply.get("level") == 2, f"bad message got {reply}")

        subscriptions = {}
        for index, topic in enumerate(SUBSCRIBE):
            subscriptions[100 + index] = topic
        ws.send(json.dumps({
            "op": "subscribe",
            "subscriptions": [
                {"id": sid, "channelId": channels[topic]["id"]} for sid, topic in subscriptions.items()
            ],
        }))
        counts = {topic: 0 for topic in SUBSCRIBE}
        first_topic = None
        robot_times = []
        landmarks = 0
        while time.monotonic() < deadline:
            if counts["/scene/robots"] >= 1 and counts["/tf"] >= 3 and counts["/scene/world"] >= 1:
                break
            try:
                frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(frame, str):
                status = json.loads(frame)
                check(status.get("op") == "status", f"unexpected text frame {status}")
                continue
            check(len(frame) > 13 and frame[0] == 0x01, f"binary frame opcode {frame[:1]!r}")
            sid, at = struct.unpack_from("<IQ", frame, 1)
            check(sid in subscriptions, f"frame for subscription {sid}, not ours")
            topic = subscriptions[sid]
            payload = json.loads(frame[13:])
            name = EXPECTED[topic]
            errors = sorted(published[name][1].iter_errors(payload), key=str) if name in published else []
            check(not errors, f"{topic}: not a valid {name}: {errors[:1]}")
            check(all(t == at for t in stamps(payload)), f"{topic}: timestamps {stamps(payload)[:2]} != frame time {at}")
            if first_topic is None:
                first_topic = topic
            counts[topic] += 1
            if topic == "/scene/world":
                by_id = {e["id"]: e for e in payload["entities"]}
                landmarks = len(by_id["landmarks"]["spheres"])
            elif topic == "/scene/robots" and counts[topic] == 1:
                ids = [e["id"] for e in payload["entities"]]
                check(ids == [f"robot/{i}" for i in range(robots)], f"/scene/robots ids {ids[:3]}")
            elif topic == "/tf":
                frames = [t["child_frame_id"] for t in payload["transforms"]]
                check(frames == [f"robot/{i}" for i in range(robots)], f"/tf frames {frames[:3]}")
                robot_times.append(at)
        check(counts["/scene/world"] >= 1, f"no world scene (received {counts})")
        check(first_topic == "/scene/world", f"first frame was {first_topic}, not the world")
        check(landmarks > 0, "the world scene has no landmark")
        check(counts["/scene/robots"] >= 1, f"no robot scene (received {counts})")
        check(counts["/tf"] >= 3, f"fewer than 3 transforms (received {counts})")
        check(robot_times == sorted(robot_times) and len(set(robot_times)) == len(robot_times), "transform times do not go forward")
    return {"ok": True, "received": counts, "landmarks": landmarks, "server": info["name"]}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", required=True)
    parser.add_argument("--schemas", required=True)
    parser.add_argument("--robots", type=int, required=True)
    parser.add_argument("--timeout", type=float, default=60.0)
    args = parser.parse_args()
    try:
        result = run(args.url, args.schemas, args.robots, args.timeout)
    except (CheckFailed, KeyError, ValueError, OSError, TypeError, struct.error) as error:
        print(f"test_foxglove_live.py: {type(error).__name__}: {error}", file=sys.stderr)
        sys.exit(1)
    print(json.dumps(result, sort_keys=True))


if __name__ == "__main__":
    main()
