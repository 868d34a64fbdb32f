#!/usr/bin/env python3
"""Checks a `navchain sim` run.mcap with the Python `mcap` reader (PyPI `mcap`, no navchain code).

Usage: test_mcap.py --mcap OUT/run.mcap --report OUT/report.json
                   [--schemas tests/foxglove_schemas] [--expect-found-out]

What it proves, against report.json of the same run (docs/SIMULATION.md, "Outputs"):
- the file opens with `mcap.reader.make_reader` and its summary lists exactly the four channels
  `/world`, `/robots/poses`, `/robots/observations`, `/ledger/blocks`, each with message
  encoding `json` and a `jsonschema` schema (named `navchain.*`) that parses as a JSON object;
- message counts: 1 world, `loops * ticks_per_loop + 1` poses (the start and one per tick),
  `robots * loops` observations, `blocks` blocks; the summary statistics agree with the
  messages actually read;
- every payload is JSON: the world has `landmarks` landmarks; each poses message has every
  robot; observations name robots in range and qualities in [0, 1]; blocks carry heights
  1..blocks in order, and their proposers and transaction counts add up to report.json's
  `proposer_counts` and `transactions`;
- log times never go backwards;
- Foxglove's conventions (docs/SIMULATION.md, "Foxglove channels"): the `foxglove.*` channels
  carry Foxglove's published JSON schemas (the files in --schemas, vendored from
  foxglove/foxglove-sdk) and every one of their messages validates against them with PyPI
  `jsonschema`; every `{sec, nsec}` timestamp equals the message's log time; `/scene/world`
  draws every landmark and wall; `/tf` has every robot each tick, frame `robot/<id>` under `world`, at
  the position `/robots/poses` gives; `/scene/robots` draws every robot once, in its frame, and
  then only robots just found out; `/log` says
  "block N final" once per block, in order; `/plot/stakes` and `/plot/navigability` have one
  message per block; a robot is drawn as found out exactly from the first `/log` line that
  names it in a contradicted claim or in evidence; route entities add up to `/plot/success`.
  With --expect-found-out, at least one robot must be found out and one route drawn.

Exit status 0 and a last stdout line `{"ok": true, ...}` when all holds; else exit 1 with the
first failed check on stderr.
"""

import argparse
import json
import os
import re
import sys
from collections import Counter

import jsonschema
from mcap.reader import make_reader

CHANNELS = {
    "/world": "navchain.World",
    "/robots/poses": "navchain.RobotPoses",
    "/robots/observations": "navchain.Observation",
    "/ledger/blocks": "navchain.Block",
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

# The published schema file of each foxglove.* schema name.
FOXGLOVE_FILES = {
    "foxglove.SceneUpdate": "SceneUpdate.json",
    "foxglove.FrameTransforms": "FrameTransforms.json",
    "foxglove.Log": "Log.json",
}

# A message each schema must refuse (a wrong type or a missing required field).
MALFORMED = {
    "foxglove.SceneUpdate": {"deletions": [], "entities": [{"id": 3}]},
    "foxglove.FrameTransforms": {"transforms": [{"child_frame_id": "robot/0"}]},
    "foxglove.Log": {"timestamp": {"sec": 0, "nsec": 0}, "level": 9, "message": "x"},
}

CONTRADICTED = re.compile(r"^contradicted claim: r(\d+) claimed l(\d+)")
EVIDENCE = re.compile(r"^evidence in block \d+: r\d+ reports r(\d+) ")
BLOCK_FINAL = re.compile(r"^block (\d+) final: ")


class CheckFailed(Exception):
    pass


def check(condition, message):
    if not condition:
        raise CheckFailed(message)


def stamp_of(log_time):
    return {"sec": log_time // 1_000_000_000, "nsec": log_time % 1_000_000_000}


def load_validators(schemas_dir):
    """A jsonschema validator per foxglove.* schema name, from the vendored published files;
    each is first shown to refuse a message that lacks a required field."""
    validators = {}
    for name, file_name in FOXGLOVE_FILES.items():
        with open(os.path.join(schemas_dir, file_name), "r", encoding="utf-8") as handle:
            published = json.load(handle)
        check(published.get("title") == name, f"{file_name}: title {published.get('title')!r}")
        cls = jsonschema.validators.validator_for(published)
        cls.check_schema(published)
        validator = cls(published)
        check(
            not validator.is_valid(MALFORMED[name]),
            f"{name}: the schema accepts a malformed message",
        )
        validators[name] = (published, validator)
    return validators


class Foxglove:
    """Checks the foxglove.* and plot channels message by message, against the navchain ones."""

    def __init__(self, report, validators):
        self.report = report
        self.validators = validators
        self.robots = report["robots"]
        self.poses = {}  # log time -> [(x, y)] from /robots/poses
        self.transforms = {}  # log time -> [(x, y)] from /tf
        self.block_logs = []
        self.found_out = {}  # robot -> log time it was found out
        self.marked = set()
        self.routes = Counter()
        self.success = None
        self.robot_scenes = 0

    def message(self, schema_name, topic, log_time, payload):
        if schema_name in self.validators:
            errors = sorted(self.validators[schema_name][1].iter_errors(payload), key=str)
            check(not errors, f"{topic} at {log_time}: not a valid {schema_name}: {errors[:1]}")
        stamp = stamp_of(log_time)
        if "timestamp" in payload:
            check(payload["timestamp"] == stamp, f"{topic} at {log_time}: timestamp {payload['timestamp']}")
        for item in payload.get("entities", []) + payload.get("transforms", []):
            check(item["timestamp"] == stamp, f"{topic} at {log_time}: entity timestamp {item['timestamp']}")
        if topic == "/robots/poses":
            self.poses[log_time] = [(r["x"], r["y"]) for r in payload["robots"]]
        elif topic == "/scene/world":
            by_id = {e["id"]: e for e in payload["entities"]}
            check(
                len(by_id["landmarks"]["spheres"]) == self.report["landmarks"],
                f"/scene/world: {len(by_id['landmarks']['spheres'])} landmark spheres",
            )
            wall_points = sum(len(line["points"]) for line in by_id["walls"]["lines"])
            check(wall_points == 2 * self.report["walls"], f"/scene/world: {wall_points} wall points")
        elif topic == "/tf":
            children = [t["child_frame_id"] for t in payload["transforms"]]
            check(children == [f"robot/{i}" for i in range(self.robots)], f"/tf at {log_time}: frames {children[:3]}...")
            check(all(t["parent_frame_id"] == "world" for t in payload["transforms"]), "/tf: parent frame")
            self.transforms[log_time] = [(t["translation"]["x"], t["translation"]["y"]) for t in payload["transforms"]]
        elif topic == "/scene/robots":
            # The first message draws every robot; later ones redraw only robots just found out.
            self.robot_scenes += 1
            ids = [e["id"] for e in payload["entities"]]
            if self.robot_scenes == 1:
                check(ids == [f"robot/{i}" for i in range(self.robots)], f"/scene/robots at {log_time}: ids")
            else:
                check(ids, f"/scene/robots at {log_time}: an update with no robot")
            for entity in payload["entities"]:
                robot = int(entity["id"].split("/")[1])
                check(entity["frame_id"] == f"robot/{robot}", f"/scene/robots: frame of robot {robot}")
                check(entity["frame_locked"] is True, f"/scene/robots: robot {robot} not frame_locked")
                shapes = len(entity["cubes"]) + len(entity["spheres"]) + len(entity["cylinders"])
                check(shapes == 1, f"/scene/robots: robot {robot} has {shapes} shapes")
                marked = any(m["key"] == "found_out" for m in entity["metadata"])
                should = robot in self.found_out
                check(marked == should, f"/scene/robots at {log_time}: robot {robot} found-out mark {marked}, expected {should}")
                if self.robot_scenes > 1:
                    check(
                        self.found_out.get(robot) == log_time and robot not in self.marked,
                        f"/scene/robots at {log_time}: robot {robot} redrawn but not just found out",
                    )
                if marked:
                    self.marked.add(robot)
        elif topic == "/log":
            text = payload["message"]
            final = BLOCK_FINAL.match(text)
            if final:
                self.block_logs.append(int(final.group(1)))
            for pattern in (CONTRADICTED, EVIDENCE):
                named = pattern.match(text)
                if named:
                    self.found_out.setdefault(int(named.group(1)), log_time)
        elif topic == "/scene/routes":
            for entity in payload["entities"]:
                label = entity["texts"][0]["text"]
                self.routes["reached" if " reached " in label else "failed"] += 1
        elif topic == "/plot/success":
            self.success = payload

    def finish(self, expect_found_out):
        check(
            self.marked == set(self.found_out),
            f"/scene/robots marked {sorted(self.marked)}, /log found out {sorted(self.found_out)}",
        )
        check(self.block_logs == list(range(1, self.report["blocks"] + 1)), f"/log block lines {self.block_logs[:10]}")
        for time, at in self.poses.items():
            got = self.transforms.get(time)
            check(got is not None, f"/tf: none at {time}")
            check(
                all(abs(a[0] - b[0]) < 1e-9 and abs(a[1] - b[1]) < 1e-9 for a, b in zip(at, got)),
                f"/tf at {time}: translations differ from /robots/poses",
            )
        total = (self.success or {}).get("reached", 0) + (self.success or {}).get("failed", 0)
        check(
            sum(self.routes.values()) == total,
            f"/scene/routes: {dict(self.routes)} routes, /plot/success says {total}",
        )
        if self.success is not None:
            check(
                self.routes["reached"] == self.success["reached"],
                f"/scene/routes: {self.routes['reached']} reached, /plot/success {self.success['reached']}",
            )
        if expect_found_out:
            check(self.found_out, "no robot was found out")
            check(total > 0, "no route was drawn")
        return {
            "found_out": sorted(self.found_out),
            "routes": dict(self.routes),
            "robot_scenes": self.robot_scenes,
        }


def run(mcap_path, report_path, schemas_dir=None, expect_found_out=False):
    with open(report_path, "r", encoding="utf-8") as handle:
        report = json.load(handle)
    validators = load_validators(schemas_dir) if schemas_dir else {}
    robots = report["robots"]
    loops = report["loops"]
    ticks = loops * report["ticks_per_loop"]
    expected = {
        "/world": 1,
        "/robots/poses": ticks + 1,
        "/robots/observations": robots * loops,
        "/ledger/blocks": report["blocks"],
        "/scene/world": 1,
        "/tf": ticks + 1,
        "/scene/links": loops,
        "/plot/stakes": report["blocks"],
        "/plot/navigability": report["blocks"],
    }
    foxglove = Foxglove(report, validators)

    with open(mcap_path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        check(summary is not None, "no summary section")
        topics = {channel.topic: channel for channel in summary.channels.values()}
        check(
            set(topics) == set(CHANNELS),
            f"channels {sorted(topics)} != {sorted(CHANNELS)}",
        )
        for topic, channel in topics.items():
            check(
                channel.message_encoding == "json",
                f"{topic}: message encoding {channel.message_encoding!r}",
            )
            schema = summary.schemas.get(channel.schema_id)
            check(schema is not None, f"{topic}: schema {channel.schema_id} missing")
            check(
                schema.encoding == "jsonschema",
                f"{topic}: schema encoding {schema.encoding!r}",
            )
            check(
                schema.name == CHANNELS[topic],
                f"{topic}: schema name {schema.name!r} != {CHANNELS[topic]!r}",
            )
            parsed = json.loads(schema.data)
            check(
                parsed.get("type") == "object" and parsed.get("title") == schema.name,
                f"{topic}: schema is not an object titled {schema.name}",
            )
            if schema.name in validators:
                check(
                    parsed == validators[schema.name][0],
                    f"{topic}: schema differs from Foxglove's published {schema.name}",
                )
        stats = summary.statistics
        check(stats is not None, "no statistics record")
        for topic, count in expected.items():
            got = stats.channel_message_counts.get(topics[topic].id, 0)
            check(got == count, f"{topic}: statistics say {got} messages, expected {count}")

        counts = Counter()
        last_time = -1
        proposers = [0] * robots
        block_txs = 0
        heights = []
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            counts[topic] += 1
            check(
                message.log_time >= last_time,
                f"{topic}: log time {message.log_time} before {last_time}",
            )
            last_time = message.log_time
            payload = json.loads(message.data)
            foxglove.message(schema.name, topic, message.log_time, payload)
            if topic == "/world":
                check(
                    len(payload["landmarks"]) == report["landmarks"],
                    f"/world: {len(payload['landmarks'])} landmarks, report says {report['landmarks']}",
                )
                check(len(payload["walls"]) == report["walls"], "/world: wall count")
            elif topic == "/robots/poses":
                ids = [robot["id"] for robot in payload["robots"]]
                check(ids == list(range(robots)), f"/robots/poses tick {payload['tick']}: robot ids")
            elif topic == "/robots/observations":
                check(0 <= payload["robot"] < robots, f"observation robot {payload['robot']}")
                for seen in payload["recognitions"]:
                    check(
                        0 <= seen["landmark"] < report["landmarks"],
                        f"observation landmark {seen['landmark']}",
                    )
                    check(0.0 <= seen["quality"] <= 1.0, f"observation quality {seen['quality']}")
            elif topic == "/ledger/blocks":
                heights.append(payload["height"])
                proposers[payload["proposer"]] += 1
                block_txs += payload["txs"]
        for topic, count in expected.items():
            check(counts[topic] == count, f"{topic}: read {counts[topic]} messages, expected {count}")
        check(heights == list(range(1, report["blocks"] + 1)), f"block heights {heights}")
        check(
            proposers == report["proposer_counts"],
            f"proposers {proposers} != report {report['proposer_counts']}",
        )
        check(
            block_txs == report["transactions"],
            f"block transactions {block_txs} != report {report['transactions']}",
        )
    result = {"ok": True, "messages": {topic: counts[topic] for topic in sorted(counts)}}
    if validators:
        result["foxglove"] = foxglove.finish(expect_found_out)
        result["validated"] = sum(
            counts[t] for t, name in CHANNELS.items() if name in validators
        )
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mcap", required=True)
    parser.add_argument("--report", required=True)
    parser.add_argument("--schemas", help="folder of Foxglove's published JSON schemas")
    parser.add_argument("--expect-found-out", action="store_true")
    args = parser.parse_args()
    try:
        result = run(args.mcap, args.report, args.schemas, args.expect_found_out)
    except (CheckFailed, KeyError, ValueError, OSError, IndexError, TypeError) as error:
        print(f"test_mcap.py: {type(error).__name__}: {error}", file=sys.stderr)
        sys.exit(1)
    print(json.dumps(result, sort_keys=True))


if __name__ == "__main__":
    main()
