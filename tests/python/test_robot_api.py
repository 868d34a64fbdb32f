#!/usr/bin/env python3
"""A robot's own software driving its navchain node, with nothing but eclipse-zenoh and
docs/ROBOT_API.md (and, for the hostile part, docs/NETWORK.md).

Two robots, r0 and r1, each talk to their own node over its robot API endpoint (a Unix socket):

1. observe: r0 and r1 report recognitions (sharing landmark 2) and a pose; the Observe of r0
   is seen final, on the `events` publication and through the `tx` query;
2. the nodes agree on Assists between the two robots on their own (docs/NETWORK.md section 6):
   an Assist co-signed by both becomes final;
3. plan, then outcome: r0 plans to landmark 3 (seen by r1 only), reports the route reached,
   and sees its NavOutcome final;
4. bad requests get an error naming the field, and nothing is signed for them;
5. a hostile client on the team network tries r0's API keys (and a forged Assist ask) and gets
   no answer; r0's node signed nothing more for it;
6. telemetry on the team network carries the pose r0 reported;
7. r1 sponsors a new identity (`member` join) and sees it final;
8. a client on the team network sends again a transaction that is already final, and hears
   r0's node refuse it (docs/NETWORK.md section 5a): `replay`, with the id, author and nonce
   the robot API gave for it.

    python tests/python/test_robot_api.py --team testnet \\
        --api0 unixsock-stream//tmp/tn/r0.api.sock --api1 unixsock-stream//tmp/tn/r1.api.sock \\
        --team-endpoint tcp/127.0.0.1:7447

Exits 0 when every check passed, 1 naming the first that failed, 2 on bad arguments. Prints one
JSON summary line on stdout. crates/cli/tests/robot_api.rs starts four real node processes and
runs this file.
"""

import argparse
import json
import queue
import sys
import time

import zenoh

TIMEOUT_S = 10.0


class Failed(Exception):
    pass


def check(condition, what):
    if not condition:
        raise Failed(what)


def open_client(endpoint):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


class Robot:
    """One robot's software: a session on its own node's API."""

    def __init__(self, endpoint, team, robot):
        self.session = open_client(endpoint)
        self.prefix = f"navchain/{team}/api/{robot}"
        self.events = queue.Queue()
        self.finalized = []
        self.subscriber = self.session.declare_subscriber(
            f"{self.prefix}/events",
            lambda sample: self.events.put(json.loads(sample.payload.to_bytes())),
        )

    def call(self, op, request):
        """Returns ("ok", document) or ("error", error document); raises on no answer."""
        payload = json.dumps(request).encode()
        for reply in self.session.get(f"{self.prefix}/{op}", payload=payload, timeout=TIMEOUT_S):
            if reply.ok is not None:
                return "ok", json.loads(reply.ok.payload.to_bytes())
            return "error", json.loads(reply.err.payload.to_bytes())
        raise Failed(f"{op}: no answer within {TIMEOUT_S} s")

    def ok(self, op, request):
        kind, document = self.call(op, request)
        check(kind == "ok", f"{op} {request}: {document}")
        return document

    def wait_for(self, found, what, deadline_s=30.0):
        """Waits until `found(event, tx)` holds for a transaction of a `finalized` event seen so
        far; returns (height, tx)."""
        deadline = time.time() + deadline_s
        while True:
            for event in self.finalized:
                for tx in event["txs"]:
                    if found(event, tx):
                        return event["height"], tx
            if time.time() >= deadline:
                raise Failed(f"{what} not final within {deadline_s} s")
            try:
                event = self.events.get(timeout=0.5)
            except queue.Empty:
                continue
            check(event["event"] == "finalized", f"unexpected event {event}")
            self.finalized.append(event)

    def wait_final(self, tx_id):
        """Waits for `tx_id` in a `finalized` event; returns (height, kind)."""
        height, tx = self.wait_for(lambda _, tx: tx["id"] == tx_id, f"transaction {tx_id}")
        return height, tx["kind"]

    def close(self):
        self.subscriber.undeclare()
        self.session.close()


# A valid ed25519 public key that no testnet robot holds (RFC 8032, test 1).
JOIN_KEY = "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a"


def recognitions(landmarks):
    return [{"landmark": landmark, "quality": 0.9} for landmark in landmarks]


def hostile(team_endpoint, team, summary):
    """A client on the team network: the API keys must not answer there."""
    session = team_session(team_endpoint)
    time.sleep(1.0)
    answers = 0
    forged = {"recognitions": recognitions([7]), "pose": {"x_m": 666.0, "y_m": 666.0}}
    for key in (
        f"navchain/{team}/api/r0/observe",
        f"navchain/{team}/api/r0/outcome",
        f"navchain/{team}/api/r0/status",
        f"navchain/{team}/api/**",
    ):
        for _ in session.get(key, payload=json.dumps(forged).encode(), timeout=2.0):
            answers += 1
        session.put(key, json.dumps(forged).encode())
    # A forged Assist ask (docs/FORMAT.md section 10) with a signature that is not r1's: the
    # node drops it unanswered.
    ask = bytes([1]) + bytes(32) + (0).to_bytes(4, "little") + (1).to_bytes(4, "little")
    ask += (0).to_bytes(8, "little") + (1).to_bytes(4, "little") + (2).to_bytes(4, "little")
    ask += bytes(64)
    for _ in session.get(f"navchain/{team}/assist/r0/r1", payload=ask, timeout=2.0):
        answers += 1
    session.close()
    summary["hostile_answers"] = answers
    check(answers == 0, f"the team network answered {answers} API or forged queries")


def team_session(team_endpoint):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([team_endpoint]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def replay_refused(r0, team_endpoint, team, summary):
    """Step 8: r0's own transactions, as its node gossips them, sent again once final."""
    session = team_session(team_endpoint)
    gossiped = queue.Queue()
    refusals = queue.Queue()
    tx_sub = session.declare_subscriber(
        f"navchain/{team}/tx/r0", lambda sample: gossiped.put(bytes(sample.payload.to_bytes())))
    refused_sub = session.declare_subscriber(
        f"navchain/{team}/refused/pyclient/*",
        lambda sample: refusals.put((str(sample.key_expr), bytes(sample.payload.to_bytes()))))
    time.sleep(1.0)
    seen = r0.ok("observe", {"recognitions": recognitions([1, 2])})
    r0.wait_final(seen["tx"])
    time.sleep(0.5)
    envelopes = []
    while not gossiped.empty():
        envelopes.append(gossiped.get())
    check(envelopes, "r0's node gossiped no transaction on its tx key")
    for envelope in envelopes:
        session.put(f"navchain/{team}/tx/pyclient", envelope)
    found = None
    deadline = time.time() + TIMEOUT_S
    while found is None and time.time() < deadline:
        try:
            key, payload = refusals.get(timeout=0.5)
        except queue.Empty:
            continue
        document = json.loads(payload)
        check(document["schema"] == 1, f"refusal schema {document['schema']}")
        check(key == f"navchain/{team}/refused/pyclient/{document['node']}", f"refusal key {key}")
        check(document["team"] == team and isinstance(document["unlisted"], int), f"refusal {document}")
        for entry in document["refused"]:
            check(len(entry["tx"]) == 64 and entry["reason"] and entry["detail"], f"entry {entry}")
            if entry["tx"] == seen["tx"] and document["node"] == "r0":
                found = entry
    tx_sub.undeclare()
    refused_sub.undeclare()
    session.close()
    check(found is not None, f"no refusal of {seen['tx']} from r0 within {TIMEOUT_S} s")
    check(found["reason"] == "replay", f"refused as {found['reason']}: {found}")
    check(found["author"] == 0 and found["nonce"] == seen["nonce"], f"refused entry {found}")
    summary["replay_refused"] = found["reason"]


def telemetry_pose(team_endpoint, team, robot, deadline_s=10.0):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([team_endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(conf)
    samples = queue.Queue()
    subscriber = session.declare_subscriber(
        f"navchain/{team}/telemetry/{robot}",
        lambda sample: samples.put(json.loads(sample.payload.to_bytes())),
    )
    try:
        deadline = time.time() + deadline_s
        while time.time() < deadline:
            try:
                doc = samples.get(timeout=0.5)
            except queue.Empty:
                continue
            if doc.get("position") is not None:
                return doc["position"], doc["assist"]
        raise Failed(f"no telemetry of {robot} with a position within {deadline_s} s")
    finally:
        subscriber.undeclare()
        session.close()


def run(args):
    summary = {}
    r0 = Robot(args.api0, args.team, "r0")
    r1 = Robot(args.api1, args.team, "r1")
    try:
        # 1. observe, and see it final.
        pose = {"x_m": 12.5, "y_m": 40.0, "yaw_rad": 1.5}
        seen0 = r0.ok("observe", {"recognitions": recognitions([1, 2]), "pose": pose})
        seen1 = r1.ok("observe", {"recognitions": recognitions([2, 3]), "pose": {"x_m": 30.0, "y_m": 41.0}})
        for field in ("tx", "nonce", "tick"):
            check(field in seen0, f"observe reply lacks {field}: {seen0}")
        height, kind = r0.wait_final(seen0["tx"])
        check(kind == "Observe", f"r0's transaction finalized as {kind}")
        status = r0.ok("tx", {"id": seen0["tx"]})
        check(status["status"] == "final" and status["height"] == height, f"tx status {status}")
        summary["observe_final_height"] = height

        # 2. An Assist between r0 and r1, agreed by their nodes, becomes final.
        assist_height, _ = r0.wait_for(
            lambda _, tx: tx["kind"] == "Assist" and tx["author"] in (0, 1),
            "an Assist between r0 and r1",
        )
        summary["assist_final_height"] = assist_height
        assist = r0.ok("status", {})["assist"]
        check(assist["asks_sent"] >= 1 and assist["cosigned"] + assist["offers_made"] >= 1,
              f"assist counters {assist}")

        # 3. plan to landmark 3 (r1's), report the route reached, see the NavOutcome final.
        deadline = time.time() + 30.0
        plan = None
        while time.time() < deadline:
            plan = r0.ok("plan", {"goal": 3, "planner": "pos", "robust": False})
            if plan["found"]:
                break
            time.sleep(0.3)
        check(plan is not None and plan["found"], f"no route to landmark 3: {plan}")
        route = plan["route"]
        check(route["robots"] == [0, 1] and route["landmarks"] == [2, 3], f"route {route}")
        check(0.0 < route["reliability"] <= 1.0, f"reliability {route['reliability']}")
        unseen = r0.ok("plan", {"goal": 9})
        check(not unseen["found"] and unseen["reason"] == "goal_unseen", f"plan to 9: {unseen}")
        outcome = r0.ok("outcome", {"route": route, "result": "reached"})
        height, kind = r0.wait_final(outcome["tx"])
        check(kind == "NavOutcome", f"the outcome finalized as {kind}")
        summary["outcome_final_height"] = height

        # 4. Bad requests: an error naming the field, and nothing signed.
        before = r0.ok("status", {})["next_nonce"]
        for op, request, field in (
            ("observe", {"recognitions": [{"landmark": 1, "quality": 1.5}]}, "recognitions[0].quality"),
            ("observe", {"recognitions": recognitions([1, 1])}, "recognitions"),
            ("observe", {"recognitions": recognitions([10_000])}, "recognitions"),
            ("observe", {"recognition": []}, "recognition"),
            ("plan", {"goal": 3, "planner": "fastest"}, "planner"),
            ("plan", {"goal": 10_000}, "goal"),
            ("outcome", {"route": {"robots": [1, 0], "landmarks": [2, 3]}, "result": "reached"}, "route.robots"),
            ("outcome", {"route": route, "result": "failed"}, "hop"),
            ("outcome", {"route": route, "result": "maybe"}, "result"),
            ("tx", {"id": "zz"}, "id"),
            ("member", {"op": "fly"}, "op"),
            ("member", {"op": "join", "key": "00ff", "bond": 1.0}, "key"),
            ("member", {"op": "join", "key": JOIN_KEY}, "bond"),
            ("member", {"op": "join", "key": JOIN_KEY, "bond": -1.0}, "bond"),
            ("member", {"op": "leave", "bond": 1.0}, "op"),
        ):
            kind, document = r0.call(op, request)
            check(kind == "error" and document["error"] == "bad_request", f"{op} {request}: {document}")
            check(document.get("field") == field, f"{op} {request}: field {document.get('field')} != {field}")
        kind, document = r0.call("launch", {})
        check(kind == "error" and document["error"] == "unknown_operation", f"launch: {document}")
        after = r0.ok("status", {})["next_nonce"]
        check(after == before, f"bad requests moved the nonce from {before} to {after}")

        # 5. The team network cannot reach the API.
        hostile(args.team_endpoint, args.team, summary)
        time.sleep(1.0)
        status = r0.ok("status", {})
        check(status["next_nonce"] == before, f"the hostile client made r0 sign: {status['next_nonce']}")
        check(status["pose"] == pose, f"the hostile client moved r0's pose: {status['pose']}")

        # 6. Telemetry carries the pose the robot reported.
        position, _ = telemetry_pose(args.team_endpoint, args.team, "r0")
        check(position == {"x_m": pose["x_m"], "y_m": pose["y_m"]}, f"telemetry position {position}")

        # 7. Membership: r1 sponsors a new identity with a bond of 1 stake, and it is final.
        robots_before = len(r1.ok("status", {})["robots"])
        join = r1.ok("member", {"op": "join", "key": JOIN_KEY, "bond": 1.0})
        height, kind = r1.wait_final(join["tx"])
        check(kind == "Member", f"the join finalized as {kind}")
        deadline = time.time() + 10.0
        while len(r1.ok("status", {})["robots"]) != robots_before + 1:
            check(time.time() < deadline, f"the team did not grow from {robots_before}")
            time.sleep(0.2)
        summary["member_final_height"] = height

        # 8. A final transaction sent again on the team network is refused, with its reason.
        replay_refused(r0, args.team_endpoint, args.team, summary)
        summary["ok"] = True
    finally:
        r0.close()
        r1.close()
    return summary


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--team", required=True)
    parser.add_argument("--api0", required=True, help="r0's robot API endpoint")
    parser.add_argument("--api1", required=True, help="r1's robot API endpoint")
    parser.add_argument("--team-endpoint", required=True, help="a node's team network endpoint")
    try:
        args = parser.parse_args()
    except SystemExit:
        return 2
    try:
        summary = run(args)
    except Failed as failure:
        print(json.dumps({"ok": False, "failed": str(failure)}))
        return 1
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
