#!/usr/bin/env python3
"""Checks a `navchain sim` run.mcap with the Python `mcap` reader (PyPI `mcap`, no navchain code).

Usage: test_mcap.py --mcap OUT/run.mcap --report OUT/report.json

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
- log times never go backwards.

Exit status 0 and a last stdout line `{"ok": true, ...}` when all holds; else exit 1 with the
first failed check on stderr.
"""

import argparse
import json
import sys
from collections import Counter

from mcap.reader import make_reader

CHANNELS = {
    "/world": "navchain.World",
    "/robots/poses": "navchain.RobotPoses",
    "/robots/observations": "navchain.Observation",
    "/ledger/blocks": "navchain.Block",
}


class CheckFailed(Exception):
    pass


def check(condition, message):
    if not condition:
        raise CheckFailed(message)


def run(mcap_path, report_path):
    with open(report_path, "r", encoding="utf-8") as handle:
        report = json.load(handle)
    robots = report["robots"]
    loops = report["loops"]
    ticks = loops * report["ticks_per_loop"]
    expected = {
        "/world": 1,
        "/robots/poses": ticks + 1,
        "/robots/observations": robots * loops,
        "/ledger/blocks": report["blocks"],
    }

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
    return {"ok": True, "messages": {topic: counts[topic] for topic in sorted(counts)}}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mcap", required=True)
    parser.add_argument("--report", required=True)
    args = parser.parse_args()
    try:
        result = run(args.mcap, args.report)
    except (CheckFailed, KeyError, ValueError, OSError) as error:
        print(f"test_mcap.py: {type(error).__name__}: {error}", file=sys.stderr)
        sys.exit(1)
    print(json.dumps(result, sort_keys=True))


if __name__ == "__main__":
    main()
