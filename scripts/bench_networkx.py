#!/usr/bin/env python3
"""Times networkx on a graph and queries written by `cargo bench -p navchain-plan --bench plan`.

The file holds `robots N`, one `e I J COST` line per directed edge of the common-landmark graph
(COST is the `pos` cost -ln reliability of I -> J), one `g L R...` line per goal landmark with
the robots that see it, and one `q S L` line per query (start robot, goal landmark).

Two searches, each per query, as a robot that cannot see its goal would run them:
- bfs: `nx.bfs_layers` from the start, stopping at the first layer that holds a robot seeing
  the goal (the peer simulator's search: fewest hops to any such robot);
- dijkstra: `nx.dijkstra_path` on the directed graph with the pos costs, to a sink node joined
  to every goal robot (the same optimum the `pos` planner finds; without the goal step's cost,
  which is constant 0 in the benchmark's quality-1 worlds with equal stakes).

Prints one JSON object: {"name", "bfs_us", "dijkstra_us", "found"} with the median microseconds
per query over the passes. Needs networkx (pip install networkx, in a venv).
"""

import argparse
import json
import statistics
import sys
import time

try:
    import networkx as nx
except ImportError:
    sys.exit("networkx is not installed (python -m venv /work/venv-bench && "
             "/work/venv-bench/bin/pip install networkx)")


def load(path):
    name, robots, edges, goals, queries = "", 0, [], {}, []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            tag = parts[0]
            if tag == "name":
                name = parts[1]
            elif tag == "robots":
                robots = int(parts[1])
            elif tag == "e":
                edges.append((int(parts[1]), int(parts[2]), float(parts[3])))
            elif tag == "g":
                goals[int(parts[1])] = [int(r) for r in parts[2:]]
            elif tag == "q":
                queries.append((int(parts[1]), int(parts[2])))
    return name, robots, edges, goals, queries


def bfs_query(graph, start, goal_robots):
    if start in goal_robots:
        return 0
    for hops, layer in enumerate(nx.bfs_layers(graph, start)):
        if not goal_robots.isdisjoint(layer):
            return hops
    return None


def dijkstra_query(digraph, start, goal, goal_robots):
    sink = ("goal", goal)
    digraph.add_node(sink)
    digraph.add_edges_from((r, sink, {"weight": 0.0}) for r in goal_robots)
    try:
        return nx.dijkstra_path(digraph, start, sink, weight="weight")
    except nx.NetworkXNoPath:
        return None
    finally:
        digraph.remove_node(sink)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--passes", type=int, default=5)
    ap.add_argument("--no-dijkstra", action="store_true")
    ap.add_argument("--max-queries", type=int, default=0,
                    help="time only the first N queries (0: all)")
    args = ap.parse_args()
    name, robots, edges, goals, queries = load(args.file)
    if args.max_queries > 0:
        queries = queries[:args.max_queries]
    graph = nx.Graph()
    graph.add_nodes_from(range(robots))
    graph.add_edges_from((i, j) for i, j, _ in edges if i < j)
    goal_sets = {g: set(rs) for g, rs in goals.items()}

    def timed(run):
        samples, found = [], 0
        for _ in range(args.passes):
            t = time.perf_counter()
            found = sum(run(s, g) is not None for s, g in queries)
            samples.append((time.perf_counter() - t) * 1e6 / len(queries))
        return statistics.median(samples), found

    bfs_us, found = timed(lambda s, g: bfs_query(graph, s, goal_sets[g]))
    dijkstra_us = None
    if not args.no_dijkstra:
        digraph = nx.DiGraph()
        digraph.add_nodes_from(range(robots))
        digraph.add_weighted_edges_from(edges)
        dijkstra_us, found_d = timed(
            lambda s, g: dijkstra_query(digraph, s, g, goal_sets[g]))
        if found_d != found:
            sys.exit(f"{name}: bfs found {found} routes but dijkstra {found_d}")
    print(json.dumps({"name": name, "bfs_us": bfs_us, "dijkstra_us": dijkstra_us,
                      "found": found}))


if __name__ == "__main__":
    main()
