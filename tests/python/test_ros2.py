#!/usr/bin/env python3
"""A ROS 2 robot's view of a navchain node, with eclipse-zenoh and rosbags only (no ROS install),
written from docs/ROS2.md and rmw_zenoh's conventions (ros2/rmw_zenoh docs/design.md).

The script plays rmw_zenoh's router (`rmw_zenohd`: a Zenoh router on the port the node's
`[ros2] connect` names) and a ROS 2 node of its own, a Zenoh peer of that router, as rmw_zenoh
sessions are. Against node r0's ROS 2 face it:

1. discovers the node and its topics and service from the liveliness tokens under
   `@ros2_lv/<domain>/`, parsing each as rmw_zenoh's `Entity::make` does;
2. checks each entity's key expression (`<domain>/<fqn>/<DDS type>/<hash>`) and type hash
   against rosbags' type store (Jazzy's standard types; navchain_msgs from the .msg/.srv files
   of ros2/navchain_msgs), and each put's attachment (33 bytes: i64 sequence number, i64
   source timestamp, GID of 16);
3. decodes status, team, blocks and replies with rosbags' CDR;
4. publishes an Observation the way a ROS 2 publisher does (its own NN and MP liveliness
   tokens, CDR payload, attachment) and sees the node's reply and the Observe finalized;
5. calls the plan service the way an rmw_zenoh client does (SC token, query with attachment,
   target ALL_COMPLETE) and checks the reply's attachment echoes the request's; publishes an
   Outcome and sees the NavOutcome finalized;
6. sends a bad CDR payload, a wrong type hash, a sample without attachment and a request the
   robot API refuses, and sees each counted in the node's status and nothing signed for it.

    python tests/python/test_ros2.py --router tcp/127.0.0.1:7447 --domain 7 --namespace /r0 \\
        --robot r0 --msgs ros2/navchain_msgs

Exits 0 when every check passed, 1 naming the first that failed. Prints one JSON summary line
on stdout. crates/cli/tests/ros2.rs starts four real node processes and runs this file.
"""

import argparse
import json
import queue
import struct
import sys
import time
from pathlib import Path

import numpy
import zenoh
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

TIMEOUT_S = 30.0
ADMIN_SPACE = "@ros2_lv"
ENTITY_KINDS = {"NN", "MP", "MS", "SS", "SC"}


class Failed(Exception):
    pass


def check(condition, what):
    if not condition:
        raise Failed(what)


# --- rmw_zenoh's liveliness tokens, parsed as liveliness_utils.cpp `Entity::make` does -------


def demangle(name):
    return name.replace("%", "/")


def parse_qos(chunk):
    """keyexpr_to_qos: 6 parts by ':', history 2 and deadline/lifespan 2, liveliness 3 by ','."""
    parts = chunk.split(":")
    if len(parts) < 6:
        return None
    sizes = {2: 2, 3: 2, 4: 2, 5: 3}
    for index, size in sizes.items():
        if len(parts[index].split(",")) < size:
            return None
    history = parts[2].split(",")
    return {
        "reliability": parts[0] or "default",
        "durability": parts[1] or "default",
        "depth": int(history[1]) if history[1] else 42,
    }


def parse_token(key):
    parts = key.split("/")
    # AdminSpace, DomainId, Zid, Nid, Id, EntityStr, Enclave, Namespace, NodeName (+4 for topics)
    if len(parts) < 9 or any(p == "" for p in parts) or parts[0] != ADMIN_SPACE:
        return None
    kind = parts[5]
    if kind not in ENTITY_KINDS:
        return None
    entity = {
        "domain": int(parts[1]),
        "zid": parts[2],
        "nid": parts[3],
        "id": parts[4],
        "kind": kind,
        "enclave": demangle(parts[6]),
        "namespace": demangle(parts[7]),
        "node": demangle(parts[8]),
        "token": key,
    }
    if kind != "NN":
        if len(parts) < 13:
            return None
        qos = parse_qos(parts[12])
        if qos is None:
            return None
        entity.update(
            topic=demangle(parts[9]), type=demangle(parts[10]), hash=demangle(parts[11]), qos=qos
        )
    return entity


def topic_keyexpr(domain, name, dds_type, type_hash):
    return f"{domain}/{name.strip('/')}/{dds_type}/{type_hash}"


def ros_type(dds_type):
    """`pkg::msg::dds_::Name_` -> `pkg/msg/Name`."""
    pkg, kind, dds, name = dds_type.split("::")
    check(dds == "dds_" and name.endswith("_"), f"not a DDS type name: {dds_type}")
    return f"{pkg}/{kind}/{name[:-1]}"


# --- attachments (rmw_zenoh attachment_helpers.cpp: zenoh-ext serialization) -------------------


def encode_attachment(sequence, timestamp_ns, gid):
    return struct.pack("<qq", sequence, timestamp_ns) + bytes([16]) + gid


def decode_attachment(raw):
    check(raw is not None, "a sample without an attachment")
    raw = raw.to_bytes() if hasattr(raw, "to_bytes") else bytes(raw)
    check(len(raw) == 33 and raw[16] == 16, f"attachment is not rmw_zenoh's 33 bytes: {raw.hex()}")
    sequence, timestamp = struct.unpack("<qq", raw[:16])
    return sequence, timestamp, raw[17:]


# --- the type store -----------------------------------------------------------------------------


def fix_srv(obj):
    """rosbags files every type under pkg/msg/; put the service's own types back under srv/."""
    if isinstance(obj, str):
        return obj.replace("/srv/msg/", "/srv/")
    if isinstance(obj, (tuple, list)):
        return type(obj)(fix_srv(x) for x in obj)
    if isinstance(obj, dict):
        return {fix_srv(k): fix_srv(v) for k, v in obj.items()}
    return obj


def type_stores(msgs_dir):
    """Jazzy's store with navchain_msgs' messages; and a store for the service's hash.

    rosbags' Jazzy store keeps ServiceEventInfo's `char[16] client_gid` as char, where rosidl
    makes it uint8; with char no service hash matches ROS 2's (e.g. AddTwoInts, whose hash
    rmw_zenoh's design.md gives), so the service's store describes it as rosidl does."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in ("Recognition", "Observation", "Outcome"):
        text = (msgs_dir / "msg" / f"{name}.msg").read_text()
        types.update(get_types_from_msg(text, f"navchain_msgs/msg/{name}"))
    request, response = (msgs_dir / "srv" / "Plan.srv").read_text().split("\n---\n")
    service = {}
    service.update(get_types_from_msg(request, "navchain_msgs/srv/Plan_Request"))
    service.update(get_types_from_msg(response, "navchain_msgs/srv/Plan_Response"))
    service = fix_srv(service)
    store.register({**types, **service})

    srv_store = get_typestore(Stores.EMPTY)
    srv_types = dict(service)
    srv_types.update(get_types_from_msg("int32 sec\nuint32 nanosec\n", "builtin_interfaces/msg/Time"))
    srv_types.update(
        get_types_from_msg(
            "uint8 event_type\nbuiltin_interfaces/Time stamp\nuint8[16] client_gid\nint64 sequence_number\n",
            "service_msgs/msg/ServiceEventInfo",
        )
    )
    srv_types.update(
        fix_srv(
            get_types_from_msg(
                "service_msgs/ServiceEventInfo info\n"
                "navchain_msgs/srv/Plan_Request[<=1] request\n"
                "navchain_msgs/srv/Plan_Response[<=1] response\n",
                "navchain_msgs/srv/Plan_Event",
            )
        )
    )
    srv_types.update(
        fix_srv(
            get_types_from_msg(
                "navchain_msgs/srv/Plan_Request request_message\n"
                "navchain_msgs/srv/Plan_Response response_message\n"
                "navchain_msgs/srv/Plan_Event event_message\n",
                "navchain_msgs/srv/Plan",
            )
        )
    )
    srv_store.register(srv_types)
    return store, srv_store


# --- the test -----------------------------------------------------------------------------------


class Face:
    """What the script sees of the node's ROS 2 face."""

    def __init__(self, args):
        self.args = args
        self.store, self.srv_store = type_stores(Path(args.msgs))
        router_conf = zenoh.Config()
        router_conf.insert_json5("mode", '"router"')
        router_conf.insert_json5("listen/endpoints", json.dumps([args.router]))
        router_conf.insert_json5("scouting/multicast/enabled", "false")
        self.router = zenoh.open(router_conf)
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", json.dumps([args.router]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.samples = {}
        self.subscribers = []
        self.tokens = []

    def discover(self):
        """The node's entities, once the node and all its 9 entities have tokens."""
        deadline = time.time() + TIMEOUT_S
        node = f"navchain_{self.args.robot}"
        while time.time() < deadline:
            entities = []
            for reply in self.session.liveliness().get(f"{ADMIN_SPACE}/{self.args.domain}/**", timeout=5.0):
                if reply.ok is None:
                    continue
                entity = parse_token(str(reply.ok.key_expr))
                check(entity is not None, f"a token rmw_zenoh could not parse: {reply.ok.key_expr}")
                if entity["node"] == node:
                    entities.append(entity)
            kinds = sorted(e["kind"] for e in entities)
            if kinds == sorted(["NN"] + ["MP"] * 6 + ["MS"] * 2 + ["SS"]):
                return entities
            time.sleep(0.5)
        raise Failed(f"node {node} and its 9 entities not seen under {ADMIN_SPACE}/{self.args.domain}")

    def subscribe(self, entity):
        key = topic_keyexpr(self.args.domain, entity["topic"], entity["type"], entity["hash"])
        inbox = queue.Queue()
        self.samples[entity["topic"]] = inbox

        def on_sample(sample):
            inbox.put((sample.payload.to_bytes(), sample.attachment))

        self.subscribers.append(self.session.declare_subscriber(key, on_sample))

    def next(self, topic, timeout=TIMEOUT_S):
        try:
            return self.samples[topic].get(timeout=timeout)
        except queue.Empty:
            raise Failed(f"nothing on {topic} within {timeout} s")

    def status(self):
        """The values of the first status sample published from now on (rosbags' CDR)."""
        inbox = self.samples[self.ns("navchain/status")]
        while not inbox.empty():
            inbox.get_nowait()
        payload, attachment = self.next(self.ns("navchain/status"))
        decode_attachment(attachment)
        msg = self.store.deserialize_cdr(payload, "diagnostic_msgs/msg/DiagnosticArray")
        check(len(msg.status) == 1, f"status has {len(msg.status)} entries")
        return {kv.key: kv.value for kv in msg.status[0].values}

    def ns(self, name):
        return f"{self.args.namespace.rstrip('/')}/{name}"


def serialize(store, typename, **fields):
    cls = store.types[typename]
    return bytes(store.serialize_cdr(cls(**fields), typename))


def run(args):
    face = Face(args)
    summary = {"ok": False}
    try:
        # 1. discovery, exactly as rmw_zenoh parses tokens.
        entities = face.discover()
        node = next(e for e in entities if e["kind"] == "NN")
        check(node["namespace"] == args.namespace, f"node namespace {node['namespace']}")
        check(node["enclave"] == "/", f"enclave {node['enclave']}")
        topics = {e["topic"]: e for e in entities if e["kind"] != "NN"}
        summary["topics"] = {t: [e["kind"], e["type"]] for t, e in sorted(topics.items())}
        expected = {
            "navchain/status": ("MP", "diagnostic_msgs/msg/DiagnosticArray"),
            "navchain/team": ("MP", "diagnostic_msgs/msg/DiagnosticArray"),
            "navchain/routes": ("MP", "visualization_msgs/msg/MarkerArray"),
            "navchain/blocks": ("MP", "std_msgs/msg/String"),
            "navchain/pose": ("MP", "geometry_msgs/msg/PoseStamped"),
            "navchain/replies": ("MP", "std_msgs/msg/String"),
            "navchain/observe": ("MS", "navchain_msgs/msg/Observation"),
            "navchain/outcome": ("MS", "navchain_msgs/msg/Outcome"),
            "navchain/plan": ("SS", "navchain_msgs/srv/Plan"),
        }
        for name, (kind, typename) in expected.items():
            entity = topics.get(face.ns(name))
            check(entity is not None, f"no entity for {face.ns(name)}: {sorted(topics)}")
            check(entity["kind"] == kind, f"{name} is {entity['kind']}, not {kind}")
            check(ros_type(entity["type"]) == typename, f"{name} type {entity['type']}")
            store = face.srv_store if kind == "SS" else face.store
            # 2. the type hash, against rosbags' type store.
            check(
                entity["hash"] == store.hash_rihs01(typename),
                f"{name}: hash {entity['hash']} != rosbags' {store.hash_rihs01(typename)}",
            )
            check(entity["qos"]["depth"] == 10, f"{name} qos {entity['qos']}")
        for name in ("navchain/status", "navchain/team", "navchain/blocks", "navchain/replies", "navchain/pose", "navchain/routes"):
            face.subscribe(topics[face.ns(name)])

        # 3. decode the periodic outputs.
        status = face.status()
        check(status.get("robot") == args.robot, f"status {status}")
        payload, attachment = face.next(face.ns("navchain/team"))
        seq1, _, gid_team = decode_attachment(attachment)
        team = face.store.deserialize_cdr(payload, "diagnostic_msgs/msg/DiagnosticArray")
        check(len(team.status) >= 4, f"team has {len(team.status)} robots")
        robots = {s.hardware_id: {kv.key: kv.value for kv in s.values} for s in team.status}
        check(float(robots["r0"]["stake"]) > 0, f"team {robots}")
        summary["team"] = {r: v["stake"] for r, v in robots.items() if float(v["stake"]) > 0}
        payload, attachment = face.next(face.ns("navchain/team"))
        seq2, _, gid_team2 = decode_attachment(attachment)
        check(seq2 > seq1 and gid_team2 == gid_team, "team: sequence numbers grow, the GID stays")

        # Our own ROS 2 node, with the tokens an rmw_zenoh node declares.
        zid = str(face.session.info.zid())
        ours = f"{ADMIN_SPACE}/{args.domain}/{zid}/0"
        face.tokens.append(face.session.liveliness().declare_token(f"{ours}/0/NN/%/%/test_robot"))
        obs_entity = topics[face.ns("navchain/observe")]
        out_entity = topics[face.ns("navchain/outcome")]
        plan_entity = topics[face.ns("navchain/plan")]

        def declare(entity, entity_id, kind):
            token = (
                f"{ours}/{entity_id}/{kind}/%/%/test_robot/{entity['topic'].replace('/', '%')}/"
                f"{entity['type']}/{entity['hash']}/::,10:,:,:,,"
            )
            check(parse_token(token) is not None, f"our own token does not parse: {token}")
            face.tokens.append(face.session.liveliness().declare_token(token))
            return topic_keyexpr(args.domain, entity["topic"], entity["type"], entity["hash"])

        observe_key = declare(obs_entity, 10, "MP")
        outcome_key = declare(out_entity, 11, "MP")
        plan_key = declare(plan_entity, 12, "SC")
        observe_pub = face.session.declare_publisher(observe_key)
        outcome_pub = face.session.declare_publisher(outcome_key)
        gid = bytes(range(0xA0, 0xB0))
        sequence = [0]

        def attachment_now():
            sequence[0] += 1
            return encode_attachment(sequence[0], time.time_ns(), gid)

        def replies_for(op):
            deadline = time.time() + TIMEOUT_S
            while time.time() < deadline:
                payload, attachment = face.next(face.ns("navchain/replies"), deadline - time.time())
                decode_attachment(attachment)
                text = face.store.deserialize_cdr(payload, "std_msgs/msg/String").data
                document = json.loads(text)
                if document.get("op") == op:
                    return document
            raise Failed(f"no reply to {op}")

        def wait_final(tx, kind):
            deadline = time.time() + TIMEOUT_S
            while time.time() < deadline:
                payload, attachment = face.next(face.ns("navchain/blocks"), deadline - time.time())
                decode_attachment(attachment)
                event = json.loads(face.store.deserialize_cdr(payload, "std_msgs/msg/String").data)
                for t in event["txs"]:
                    if t["id"] == tx:
                        check(t["kind"] == kind, f"{tx} final as {t['kind']}, not {kind}")
                        return event["height"]
            raise Failed(f"{kind} {tx} not final within {TIMEOUT_S} s")

        # 4. an observation, as a ROS 2 publisher sends it.
        store = face.store
        Header = store.types["std_msgs/msg/Header"]
        Time = store.types["builtin_interfaces/msg/Time"]
        Pose = store.types["geometry_msgs/msg/Pose"]
        Point = store.types["geometry_msgs/msg/Point"]
        Quaternion = store.types["geometry_msgs/msg/Quaternion"]
        Recognition = store.types["navchain_msgs/msg/Recognition"]
        goal = 2
        observation = serialize(
            store,
            "navchain_msgs/msg/Observation",
            header=Header(stamp=Time(sec=1, nanosec=0), frame_id="map"),
            recognitions=[Recognition(landmark=goal, quality=0.9), Recognition(landmark=5, quality=0.6)],
            pose_known=True,
            pose=Pose(position=Point(x=3.5, y=-2.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        )
        time.sleep(1.0)  # let the node's subscriber see our publisher's route
        observe_pub.put(observation, attachment=attachment_now())
        reply = replies_for("observe")
        check("ok" in reply, f"observe refused: {reply}")
        tx = reply["ok"]["tx"]
        summary["observe_final_height"] = wait_final(tx, "Observe")
        payload, attachment = face.next(face.ns("navchain/pose"))
        decode_attachment(attachment)
        pose = store.deserialize_cdr(payload, "geometry_msgs/msg/PoseStamped")
        check((pose.pose.position.x, pose.pose.position.y) == (3.5, -2.0), f"pose {pose}")

        # 5. the plan service, as an rmw_zenoh client calls it.
        def plan(goal_landmark, planner=""):
            request = serialize(
                face.srv_store, "navchain_msgs/srv/Plan_Request", goal=goal_landmark, planner=planner, robust=False
            )
            sequence[0] += 1
            attachment = encode_attachment(sequence[0], time.time_ns(), gid)
            replies = face.session.get(
                plan_key,
                payload=request,
                attachment=attachment,
                target=zenoh.QueryTarget.ALL_COMPLETE,
                timeout=TIMEOUT_S,
            )
            for r in replies:
                check(r.ok is not None, f"plan: error reply {r.err}")
                seq, _, reply_gid = decode_attachment(r.ok.attachment)
                check(seq == sequence[0] and reply_gid == gid, "plan: the reply's attachment does not echo the request's")
                return face.srv_store.deserialize_cdr(r.ok.payload.to_bytes(), "navchain_msgs/srv/Plan_Response")
            raise Failed("plan: no reply")

        route = plan(goal)
        check(route.found and list(route.robots) == [0] and list(route.landmarks) == [goal], f"route {route}")
        payload, attachment = face.next(face.ns("navchain/routes"))
        decode_attachment(attachment)
        markers = store.deserialize_cdr(payload, "visualization_msgs/msg/MarkerArray").markers
        check(markers[0].action == 3 and markers[1].text.startswith("hop 0"), f"route markers {markers}")
        summary["route"] = {"robots": [int(r) for r in route.robots], "landmarks": [int(l) for l in route.landmarks], "height": int(route.height)}
        outcome = serialize(
            store,
            "navchain_msgs/msg/Outcome",
            robots=numpy.array([0], dtype=numpy.uint32),
            landmarks=numpy.array([goal], dtype=numpy.uint32),
            reached=True, hop=0, absent_landmark=-1, claimant=-1,
        )
        outcome_pub.put(outcome, attachment=attachment_now())
        reply = replies_for("outcome")
        check("ok" in reply, f"outcome refused: {reply}")
        summary["outcome_final_height"] = wait_final(reply["ok"]["tx"], "NavOutcome")

        # 6. bad inputs: counted, dropped, nothing signed.
        before = face.status()
        wrong_hash = topic_keyexpr(args.domain, obs_entity["topic"], obs_entity["type"], "RIHS01_" + "0" * 64)
        face.session.put(wrong_hash, observation, attachment=attachment_now())
        observe_pub.put(b"\x00\x01\x00\x00\x07", attachment=attachment_now())  # not an Observation
        observe_pub.put(observation)  # no attachment
        bad_quality = serialize(
            store,
            "navchain_msgs/msg/Observation",
            header=Header(stamp=Time(sec=1, nanosec=0), frame_id="map"),
            recognitions=[Recognition(landmark=goal, quality=1.5)],
            pose_known=False,
            pose=Pose(position=Point(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        )
        observe_pub.put(bad_quality, attachment=attachment_now())
        refused = replies_for("observe")
        check(
            refused.get("error", {}).get("field") == "recognitions[0].quality",
            f"a quality of 1.5 was not refused by field: {refused}",
        )
        bad_goal = plan(10_000)
        check(not bad_goal.found and bad_goal.reason == "bad_request", f"plan to landmark 10000: {bad_goal}")
        deadline = time.time() + TIMEOUT_S
        while True:
            after = face.status()
            delta = {
                k: int(after[f"ros2.{k}"]) - int(before[f"ros2.{k}"])
                for k in ("refused_type", "refused_cdr", "refused_attachment", "refused_request")
            }
            if all(v >= 1 for v in delta.values()) or time.time() > deadline:
                break
        check(delta == {"refused_type": 1, "refused_cdr": 1, "refused_attachment": 1, "refused_request": 2}, f"counted {delta}")
        check(after["next_nonce"] == before["next_nonce"], f"a bad input was signed: nonce {before['next_nonce']} -> {after['next_nonce']}")
        summary["refused"] = delta
        summary["ok"] = True
    finally:
        for token in face.tokens:
            token.undeclare()
        face.session.close()
        face.router.close()
    return summary


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--router", required=True, help="the endpoint to listen on as the rmw_zenoh router")
    parser.add_argument("--domain", type=int, default=0)
    parser.add_argument("--namespace", default="/")
    parser.add_argument("--robot", default="r0")
    parser.add_argument("--msgs", default=str(Path(__file__).resolve().parents[2] / "ros2" / "navchain_msgs"))
    args = parser.parse_args()
    try:
        summary = run(args)
    except Failed as failure:
        print(json.dumps({"ok": False, "failed": str(failure)}))
        return 1
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
