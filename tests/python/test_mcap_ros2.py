#!/usr/bin/env python3
"""Checks a `navchain sim` run.ros2.mcap as a ROS 2 recording, with no navchain code and no ROS
install: PyPI `mcap` and `mcap-ros2-support` (Foxglove's ROS 2 decoder, the one its tools use)
decode it, and `rosbags` (a ROS 2 type store) checks that each schema is the ROS 2 type it names.

Usage: test_mcap_ros2.py --mcap OUT/run.ros2.mcap --report OUT/report.json --msgs ros2/navchain_msgs

What it proves (docs/SIMULATION.md, "Outputs"):
- the header's profile is `ros2`; the summary lists exactly the four channels `/world`
  (`visualization_msgs/msg/MarkerArray`), `/robots/poses` (`geometry_msgs/msg/PoseArray`),
  `/robots/observations` (`navchain_msgs/msg/Observation`), `/ledger/blocks`
  (`std_msgs/msg/String`), each with message encoding `cdr` and a `ros2msg` schema;
- each schema is the type it names: rosbags parses the schema text, and the RIHS01 hash of what
  it parsed equals the hash of ROS 2 Jazzy's own type (rosbags' Jazzy store), or for
  navchain_msgs the hash of ros2/navchain_msgs' .msg files: field for field the same type;
- every message decodes with mcap-ros2-support's decoder, and also with rosbags' CDR
  deserializer against Jazzy's types;
- message counts match report.json as for run.mcap (1 world, `loops * ticks_per_loop + 1`
  poses, `robots * loops` observations, `blocks` blocks); the world has one sphere per landmark
  and one box per wall; every poses message has every robot; observations name robots
  `r0..` with qualities in (0, 1]; blocks carry heights 1..blocks in order and their
  proposers add up to report.json's `proposer_counts`; header stamps equal log times.

Exit status 0 and a last stdout line `{"ok": true, ...}` when all holds; else exit 1 with the
first failed check on stderr.
"""

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

CHANNELS = {
    "/world": "visualization_msgs/msg/MarkerArray",
    "/robots/poses": "geometry_msgs/msg/PoseArray",
    "/robots/observations": "navchain_msgs/msg/Observation",
    "/ledger/blocks": "std_msgs/msg/String",
}
SEPARATOR = "=" * 80


class CheckFailed(Exception):
    pass


def check(condition, message):
    if not condition:
        raise CheckFailed(message)


def schema_types(name, text):
    """The types a ros2msg schema defines, parsed by rosbags: `name` and each `MSG:` section."""
    types = {}
    sections = text.split(SEPARATOR + "\n")
    types.update(get_types_from_msg(sections[0], name))
    for section in sections[1:]:
        first, _, body = section.partition("\n")
        check(first.startswith("MSG: "), f"{name}: a schema section starts {first!r}")
        sub = first[len("MSG: "):]
        pkg, _, short = sub.partition("/")
        types.update(get_types_from_msg(body, f"{pkg}/msg/{short}"))
    return types


def reference_store(msgs_dir):
    """Jazzy's types, with navchain_msgs' messages from their .msg files."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in ("Recognition", "Observation"):
        text = (msgs_dir / "msg" / f"{name}.msg").read_text()
        types.update(get_types_from_msg(text, f"navchain_msgs/msg/{name}"))
    store.register(types)
    return store


def check_schema(name, text, reference):
    """The schema's type has the reference type's RIHS01 hash (the same fields, all the way down)."""
    parsed = get_typestore(Stores.EMPTY)
    parsed.register(schema_types(name, text))
    got, want = parsed.hash_rihs01(name), reference.hash_rihs01(name)
    check(got == want, f"{name}: the schema's type hashes to {got}, ROS 2's {name} to {want}")
    return got


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def run(mcap_path, report_path, msgs_dir):
    report = json.loads(Path(report_path).read_text(encoding="utf-8"))
    robots, loops = report["robots"], report["loops"]
    expected = {
        "/world": 1,
        "/robots/poses": loops * report["ticks_per_loop"] + 1,
        "/robots/observations": robots * loops,
        "/ledger/blocks": report["blocks"],
    }
    reference = reference_store(Path(msgs_dir))
    counts = Counter()
    hashes = {}
    heights = []
    proposers = Counter()
    last_time = 0
    with open(mcap_path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        check(header.profile == "ros2", f"profile {header.profile!r}, not 'ros2'")
        summary = reader.get_summary()
        check(summary is not None, "no summary section")
        topics = {c.topic: c for c in summary.channels.values()}
        check(set(topics) == set(CHANNELS), f"channels {sorted(topics)}")
        for topic, typename in CHANNELS.items():
            channel = topics[topic]
            schema = summary.schemas[channel.schema_id]
            check(channel.message_encoding == "cdr", f"{topic}: encoding {channel.message_encoding}")
            check(schema.encoding == "ros2msg", f"{topic}: schema encoding {schema.encoding}")
            check(schema.name == typename, f"{topic}: schema {schema.name}, not {typename}")
            hashes[typename] = check_schema(typename, schema.data.decode(), reference)
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            topic = channel.topic
            counts[topic] += 1
            check(message.log_time >= last_time, f"{topic}: log time goes back at {message.log_time}")
            last_time = message.log_time
            # The same bytes through rosbags' CDR, against Jazzy's (or navchain_msgs') type.
            again = reference.deserialize_cdr(message.data, schema.name)
            if topic == "/world":
                spheres = [m for m in decoded.markers if m.ns == "landmarks" and m.type == 2]
                boxes = [m for m in decoded.markers if m.ns == "walls" and m.type == 1]
                check(len(spheres) == report["landmarks"], f"world: {len(spheres)} landmarks")
                check(len(boxes) == report["walls"], f"world: {len(boxes)} walls")
                check(len(again.markers) == len(decoded.markers), "world: rosbags disagrees")
            elif topic == "/robots/poses":
                check(len(decoded.poses) == robots, f"poses: {len(decoded.poses)} robots")
                check(stamp_ns(decoded.header) == message.log_time, "poses: stamp is not the log time")
                check(len(again.poses) == robots, "poses: rosbags disagrees")
            elif topic == "/robots/observations":
                frame = decoded.header.frame_id
                check(frame.startswith("r") and 0 <= int(frame[1:]) < robots, f"observation frame {frame}")
                check(stamp_ns(decoded.header) == message.log_time, "observation: stamp is not the log time")
                for r in decoded.recognitions:
                    check(0 < r.quality <= 1 and 0 <= r.landmark < report["landmarks"], f"recognition {r}")
                check(len(again.recognitions) == len(decoded.recognitions), "observation: rosbags disagrees")
            else:
                block = json.loads(decoded.data)
                check(again.data == decoded.data, "block: rosbags disagrees")
                heights.append(block["height"])
                proposers[block["proposer"]] += 1
        stats = summary.statistics
        check(stats is not None and stats.message_count == sum(counts.values()), "statistics disagree")
    for topic, want in expected.items():
        check(counts[topic] == want, f"{topic}: {counts[topic]} messages, report.json says {want}")
    check(heights == list(range(1, report["blocks"] + 1)), f"block heights {heights}")
    by_robot = [proposers[r] for r in range(robots)]
    check(by_robot == report["proposer_counts"], f"proposers {by_robot} != {report['proposer_counts']}")
    return {"ok": True, "messages": dict(counts), "type_hashes": hashes}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mcap", required=True)
    parser.add_argument("--report", required=True)
    parser.add_argument("--msgs", default=str(Path(__file__).resolve().parents[2] / "ros2" / "navchain_msgs"))
    args = parser.parse_args()
    try:
        summary = run(args.mcap, args.report, args.msgs)
    except CheckFailed as failure:
        print(f"test_mcap_ros2.py: {failure}", file=sys.stderr)
        return 1
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
