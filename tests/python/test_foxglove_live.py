#!/usr/bin/env python3
"""Checks `navchain sim --live` or a node's live view as Foxglove would see it, with PyPI `websockets` (no navchain code).

Usage: test_foxglove_live.py --url ws://127.0.0.1:PORT --schemas tests/foxglove_schemas --robots N
       test_foxglove_live.py --url ... --schemas ... --robots 4 --team testnet \
           --api unixsock-stream//tmp/tn/r0.api.sock --api ... (one per robot, r0 first)

With `--api` (a node's view, `navchain node --live` or `[foxglove] listen`, docs/VIEWING.md
"A node's live view"), it first plays each robot's own software through its robot API
(docs/ROBOT_API.md, PyPI eclipse-zenoh): robot i reports the pose (10 + 10 i, 20) and
recognitions of landmarks 0, 1, 2 and 10 + i. Then it checks what a node can know: transforms
of every robot at the reported poses (a transform may hold fewer robots until every teammate's
telemetry arrived), landmarks 0..2 placed at the mean of the robots' poses (the node's estimate),
links to the shared landmarks only, and, from the node's own chain, a `block N final` log line
and a stakes plot message with every robot.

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
NODE_SUBSCRIBE = SUBSCRIBE + ["/scene/links", "/plot/stakes"]
SHARED = [0, 1, 2]


def pose_of(robot):
    return (10.0 + 10.0 * robot, 20.0)


def feed_robot_apis(team, endpoints):
    """Each robot's software reports one observation through its node's robot API."""
    import zenoh

    for robot, endpoint in enumerate(endpoints):
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        session = zenoh.open(conf)
        try:
            x, y = pose_of(robot)
            request = {
                "recognitions": [{"landmark": l, "quality": 0.9} for l in SHARED + [10 + robot]],
                "pose": {"x_m": x, "y_m": y},
            }
            answered = False
            for reply in session.get(f"navchain/{team}/api/r{robot}/observe", payload=json.dumps(request).encode(), timeout=10.0):
                check(reply.ok is not None, f"robot api r{robot} refused the observation: {reply.err and reply.err.payload.to_bytes()}")
                answered = True
                break
            check(answered, f"robot api r{robot} did not answer")
        finally:
            session.close()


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


def run(url, schemas_dir, robots, timeout, team=None, apis=()):
    node = bool(apis)
    if node:
        check(len(apis) == robots, f"{len(apis)} --api for {robots} robots")
        feed_robot_apis(team, apis)
    subscribe = NODE_SUBSCRIBE if node else SUBSCRIBE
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
        for index, topic in enumerate(subscribe):
            subscriptions[100 + index] = topic
        ws.send(json.dumps({
            "op": "subscribe",
            "subscriptions": [
                {"id": sid, "channelId": channels[topic]["id"]} for sid, topic in subscriptions.items()
            ],
        }))
        counts = {topic: 0 for topic in subscribe}
        first_topic = None
        robot_times = []
        landmarks = 0
        full_tf = 0
        blocks_logged = 0
        stakes_robots = 0
        linked = set()
        last_world = []

        def done():
            base = counts["/scene/robots"] >= 1 and counts["/scene/world"] >= 1
            if not node:
                return base and counts["/tf"] >= 3
            return base and full_tf >= 3 and landmarks >= len(SHARED) and blocks_logged >= 1 and stakes_robots >= robots and linked

        while time.monotonic() < deadline:
            if done():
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
                last_world = [
                    (round(s["pose"]["position"]["x"], 6), round(s["pose"]["position"]["y"], 6))
                    for s in by_id["landmarks"]["spheres"]
                ]
            elif topic == "/scene/robots" and counts[topic] == 1:
                ids = [e["id"] for e in payload["entities"]]
                if node:
                    # Every robot of the genesis (a testnet's submit-only robots too), in order.
                    check(ids[:robots] == [f"robot/{i}" for i in range(robots)], f"/scene/robots ids {ids[:3]}")
                    check(ids == [f"robot/{i}" for i in range(len(ids))], f"/scene/robots ids {ids[:3]}")
                else:
                    check(ids == [f"robot/{i}" for i in range(robots)], f"/scene/robots ids {ids[:3]}")
            elif topic == "/tf":
                frames = [t["child_frame_id"] for t in payload["transforms"]]
                every = [f"robot/{i}" for i in range(robots)]
                if node:
                    check(set(frames) <= set(every), f"/tf frames {frames[:3]}")
                    for t in payload["transforms"]:
                        robot = int(t["child_frame_id"].split("/")[1])
                        got = (t["translation"]["x"], t["translation"]["y"])
                        check(got == pose_of(robot), f"robot {robot} at {got}, reported {pose_of(robot)}")
                    if frames == every:
                        full_tf += 1
                else:
                    check(frames == every, f"/tf frames {frames[:3]}")
                robot_times.append(at)
            elif topic == "/log":
                if payload["message"].startswith("block ") and " final: " in payload["message"]:
                    blocks_logged += 1
            elif topic == "/plot/stakes":
                stakes_robots = len(payload["stakes"])
                check(payload["total"] > 0, f"stakes total {payload['total']}")
            elif topic == "/scene/links":
                linked = set()
                for e in payload["entities"]:
                    for line in e["lines"]:
                        points = line["points"]
                        for b in points[1::2]:
                            linked.add((round(b["x"], 6), round(b["y"], 6)))
        check(counts["/scene/world"] >= 1, f"no world scene (received {counts})")
        check(first_topic == "/scene/world", f"first frame was {first_topic}, not the world")
        check(landmarks > 0, "the world scene has no landmark")
        check(counts["/scene/robots"] >= 1, f"no robot scene (received {counts})")
        check(counts["/tf"] >= 3, f"fewer than 3 transforms (received {counts})")
        check(robot_times == sorted(robot_times) and len(set(robot_times)) == len(robot_times), "transform times do not go forward")
        if node:
            check(full_tf >= 3, f"fewer than 3 transforms with every robot ({full_tf})")
            check(blocks_logged >= 1, f"no 'block N final' log line (received {counts})")
            check(stakes_robots >= robots, f"stakes plot has {stakes_robots} robots")
            # The last world and links came after every robot's telemetry (they precede the full
            # transforms waited for). Landmarks 0..2, seen by all, sit at the mean pose; landmark
            # 10 + i, seen by robot i alone, at its pose; links end only at shared landmarks.
            mean = (
                round(sum(pose_of(r)[0] for r in range(robots)) / robots, 6),
                round(sum(pose_of(r)[1] for r in range(robots)) / robots, 6),
            )
            expected = sorted([mean] * len(SHARED) + [pose_of(r) for r in range(robots)])
            check(sorted(last_world) == expected, f"landmarks at {sorted(last_world)}, expected {expected}")
            check(linked == {mean}, f"links end at {sorted(linked)[:4]}, expected only {mean}")
    return {"ok": True, "received": counts, "landmarks": landmarks, "server": info["name"], "blocks_logged": blocks_logged, "full_tf": full_tf}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", required=True)
    parser.add_argument("--schemas", required=True)
    parser.add_argument("--robots", type=int, required=True)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--team", default="testnet")
    parser.add_argument("--api", action="append", default=[], help="a robot API endpoint, one per robot in order")
    args = parser.parse_args()
    try:
        result = run(args.url, args.schemas, args.robots, args.timeout, args.team, args.api)
    except (CheckFailed, KeyError, ValueError, OSError, TypeError, struct.error) as error:
        print(f"test_foxglove_live.py: {type(error).__name__}: {error}", file=sys.stderr)
        sys.exit(1)
    print(json.dumps(result, sort_keys=True))


if __name__ == "__main__":
    main()
