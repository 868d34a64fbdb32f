//! Planner properties on random worlds, checked against independent, naive implementations.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::VecDeque;

use navchain_core::{Alpha, LandmarkId, Point, Recognitions, RobotId};
use navchain_plan::{
    ALPHA_FLOOR, Chain, LandmarkGraph, LedgerOrder, PlanInputs, Planner, PlannerKind, Reliability,
    RscParams,
};
use proptest::prelude::*;

/// Float rows as recognitions (rounded to 1/10000), validated.
fn recognitions_of(n: usize, m: usize, rows: Vec<Vec<(LandmarkId, f64)>>) -> Recognitions {
    let rows = rows
        .into_iter()
        .map(|row| {
            row.into_iter()
                .map(|(l, q)| navchain_core::Recognition::from_f64(l, q).unwrap())
                .collect()
        })
        .collect();
    Recognitions::new(n, m, rows).unwrap()
}

/// A random recognition matrix: n robots, m landmarks, each entry present with chance `p`.
fn recognitions() -> impl Strategy<Value = Recognitions> {
    (1usize..24, 1usize..24, 0.02f64..0.4).prop_flat_map(|(n, m, p)| {
        proptest::collection::vec(
            proptest::collection::vec((0.0f64..1.0, 0.05f64..=1.0), m),
            n,
        )
        .prop_map(move |cells| {
            let rows = cells
                .into_iter()
                .map(|row| {
                    row.into_iter()
                        .enumerate()
                        .filter(|(_, (u, _))| *u < p)
                        .map(|(k, (_, q))| (LandmarkId(k as u32), q))
                        .collect()
                })
                .collect();
            recognitions_of(n, m, rows)
        })
    })
}

/// A random world of the peer's kind: points in 200 x 200, recognition by range 50.
fn range_world() -> impl Strategy<Value = Recognitions> {
    (2usize..40, 1usize..40).prop_flat_map(|(n, m)| {
        let point = (0.0f64..200.0, 0.0f64..200.0).prop_map(|(x, y)| Point::new(x, y));
        (
            proptest::collection::vec(point.clone(), n),
            proptest::collection::vec(point, m),
        )
            .prop_map(|(robots, landmarks)| Recognitions::by_range(&robots, &landmarks, &[], 50.0))
    })
}

/// The peer simulator's search, written independently: adjacency by comparing every pair of
/// robots over every landmark, then a textbook BFS whose goal is any robot seeing `goal`.
fn naive_bfs_hops(q: &Recognitions, start: usize, goal: usize) -> Option<usize> {
    let n = q.robots();
    let sees = |i: usize, k: usize| q.quality(i, k) > 0.0;
    let adjacent =
        |i: usize, j: usize| i != j && (0..q.landmarks()).any(|k| sees(i, k) && sees(j, k));
    let mut dist = vec![usize::MAX; n];
    let mut queue = VecDeque::from([start]);
    dist[start] = 0;
    while let Some(u) = queue.pop_front() {
        if sees(u, goal) {
            return Some(dist[u]);
        }
        for v in 0..n {
            if dist[v] == usize::MAX && adjacent(u, v) {
                dist[v] = dist[u] + 1;
                queue.push_back(v);
            }
        }
    }
    None
}

/// The best `-ln` reliability from `start` to every goal landmark (`None` where unreachable),
/// by Bellman-Ford over hop costs computed naively from `Q`.
fn naive_best_costs(
    q: &Recognitions,
    stakes: &[f64],
    start: usize,
    robust: bool,
) -> Vec<Option<f64>> {
    let n = q.robots();
    let s_max = stakes.iter().copied().fold(0.0, f64::max);
    let tau = |j: usize| stakes[j] / s_max;
    let hop = |i: usize, j: usize| -> Option<f64> {
        let w: Vec<f64> = (0..q.landmarks())
            .map(|k| q.quality(i, k) * q.quality(j, k))
            .filter(|w| *w > 0.0)
            .collect();
        if i == j || w.is_empty() {
            return None;
        }
        let p = if robust {
            1.0 - w.iter().map(|w| 1.0 - w).product::<f64>()
        } else {
            w.iter().copied().fold(0.0, f64::max)
        };
        // alpha = 1 everywhere in these tests, so a_ij = 1.
        Some(-(tau(j) * p).ln())
    };
    let costs: Vec<Vec<Option<f64>>> = (0..n)
        .map(|i| (0..n).map(|j| hop(i, j)).collect())
        .collect();
    let mut dist = vec![f64::INFINITY; n];
    dist[start] = 0.0;
    for _ in 0..n {
        for i in 0..n {
            for j in 0..n {
                if let Some(c) = costs[i][j]
                    && dist[i] + c < dist[j]
                {
                    dist[j] = dist[i] + c;
                }
            }
        }
    }
    (0..q.landmarks())
        .map(|goal| {
            (0..n)
                .filter(|&k| q.quality(k, goal) > 0.0 && dist[k].is_finite())
                .map(|k| {
                    let trust = if k == start { 1.0 } else { tau(k) };
                    dist[k] - (trust * q.quality(k, goal)).ln()
                })
                .min_by(f64::total_cmp)
        })
        .collect()
}

/// Checks a chain directly against `Q`, without the graph.
fn assert_valid(q: &Recognitions, chain: &Chain, start: usize, goal: usize) {
    assert_eq!(chain.robots[0], RobotId(start as u32));
    assert_eq!(chain.robots.len(), chain.landmarks.len());
    assert_eq!(*chain.landmarks.last().unwrap(), LandmarkId(goal as u32));
    for (i, (r, l)) in chain.robots.iter().zip(&chain.landmarks).enumerate() {
        assert!(
            q.quality(r.index(), l.index()) > 0.0,
            "r_{i} does not see l_{i}"
        );
        if let Some(next) = chain.robots.get(i + 1) {
            assert!(
                q.quality(next.index(), l.index()) > 0.0,
                "r_{} does not see l_{i}",
                i + 1
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    // bfs's hop count equals the naive peer BFS on random recognition matrices, for every
    // start and goal, including "no route".
    #[test]
    fn bfs_matches_naive_bfs(q in recognitions()) {
        let graph = LandmarkGraph::from_recognitions(&q).unwrap();
        let mut planner = Planner::new(graph.robots());
        for start in 0..q.robots() {
            for goal in 0..q.landmarks() {
                let hops = planner.bfs_hops(&graph, RobotId(start as u32), LandmarkId(goal as u32)).unwrap();
                prop_assert_eq!(hops, naive_bfs_hops(&q, start, goal));
                let chain = planner.bfs(&graph, RobotId(start as u32), LandmarkId(goal as u32), false).unwrap();
                prop_assert_eq!(chain.map(|c| c.hops()), hops);
            }
        }
    }

    // The same agreement on the peer's kind of world (range 50 in 200 x 200).
    #[test]
    fn bfs_matches_naive_bfs_on_range_worlds(q in range_world(), start_pick in 0usize..1000, goal_pick in 0usize..1000) {
        let graph = LandmarkGraph::from_recognitions(&q).unwrap();
        let (start, goal) = (start_pick % q.robots(), goal_pick % q.landmarks());
        let mut planner = Planner::new(graph.robots());
        let hops = planner.bfs_hops(&graph, RobotId(start as u32), LandmarkId(goal as u32)).unwrap();
        prop_assert_eq!(hops, naive_bfs_hops(&q, start, goal));
    }

    // Every planner, plain and robust, returns a valid chain exactly when bfs finds a route;
    // rsc is never shorter than bfs, and robust chains list every shared landmark of a hop.
    #[test]
    fn every_planner_chain_is_valid(q in recognitions(), seed in any::<u64>()) {
        let graph = LandmarkGraph::from_recognitions(&q).unwrap();
        let mut inputs = PlanInputs::uniform(&graph);
        inputs.rsc = RscParams { shortcuts: 6, rounds: 3, seed };
        let mut planner = Planner::new(graph.robots());
        for start in 0..q.robots() {
            for goal in 0..q.landmarks() {
                let (s, g) = (RobotId(start as u32), LandmarkId(goal as u32));
                let fewest = planner.bfs_hops(&graph, s, g).unwrap();
                for kind in PlannerKind::ALL {
                    for robust in [false, true] {
                        let chain = planner.plan(&graph, &inputs, kind, robust, s, g).unwrap();
                        prop_assert_eq!(chain.is_some(), fewest.is_some());
                        let Some(chain) = chain else { continue };
                        assert_valid(&q, &chain, start, goal);
                        chain.validate(&graph, s, g).unwrap();
                        prop_assert!(chain.hops() >= fewest.unwrap());
                        if kind == PlannerKind::Bfs {
                            prop_assert_eq!(chain.hops(), fewest.unwrap());
                        }
                        prop_assert_eq!(chain.is_robust(), robust);
                        if robust {
                            for (hop, pair) in chain.robots.windows(2).enumerate() {
                                let expect = (0..q.landmarks())
                                    .filter(|&k| q.quality(pair[0].index(), k) > 0.0 && q.quality(pair[1].index(), k) > 0.0)
                                    .count();
                                prop_assert_eq!(chain.hop_landmarks[hop].len(), expect);
                            }
                        }
                    }
                }
            }
        }
    }

    // With robots avoided, no planner routes through one (nor ends at one), and each finds a
    // route exactly when the graph without them has one (naive BFS on the rows left).
    #[test]
    fn avoided_robots_are_never_on_a_route(q in recognitions(), mask in any::<u32>()) {
        let graph = LandmarkGraph::from_recognitions(&q).unwrap();
        let inputs = PlanInputs::uniform(&graph);
        let mut planner = Planner::new(graph.robots());
        for start in 0..q.robots() {
            let avoided: Vec<RobotId> = (0..q.robots())
                .filter(|&r| r != start && mask >> (r % 32) & 1 == 1)
                .map(|r| RobotId(r as u32))
                .collect();
            // The same world with the avoided robots' rows emptied.
            let rows = (0..q.robots())
                .map(|r| match avoided.contains(&RobotId(r as u32)) {
                    true => Vec::new(),
                    false => (0..q.landmarks())
                        .filter(|&k| q.quality(r, k) > 0.0)
                        .map(|k| (LandmarkId(k as u32), q.quality(r, k)))
                        .collect(),
                })
                .collect();
            let without = recognitions_of(q.robots(), q.landmarks(), rows);
            planner.set_avoided(&avoided);
            for goal in 0..q.landmarks() {
                let (s, g) = (RobotId(start as u32), LandmarkId(goal as u32));
                let expected = naive_bfs_hops(&without, start, goal);
                for kind in PlannerKind::ALL {
                    for robust in [false, true] {
                        let chain = planner.plan(&graph, &inputs, kind, robust, s, g).unwrap();
                        prop_assert_eq!(chain.is_some(), expected.is_some(), "{:?} {:?}", kind, avoided);
                        if let Some(chain) = chain {
                            chain.validate(&graph, s, g).unwrap();
                            prop_assert!(chain.robots.iter().all(|r| !avoided.contains(r)), "{:?}", chain.robots);
                        }
                    }
                }
            }
        }
        planner.set_avoided(&[]);
    }

    // pos finds a route whose reliability is the best possible (naive Bellman-Ford), for
    // random stakes, plain and robust.
    #[test]
    fn pos_is_optimal(q in recognitions(), stakes_seed in proptest::collection::vec(0.05f64..5.0, 24)) {
        let stakes: Vec<f64> = stakes_seed[..q.robots()].to_vec();
        let graph = LandmarkGraph::from_recognitions(&q).unwrap();
        let rel = Reliability::new(&graph, &stakes, &Alpha::OffDiagonalOnes).unwrap();
        let mut planner = Planner::new(graph.robots());
        for start in 0..q.robots() {
            for robust in [false, true] {
                let best_costs = naive_best_costs(&q, &stakes, start, robust);
                for (goal, &best) in best_costs.iter().enumerate() {
                    let chain = planner.pos(&graph, &rel, RobotId(start as u32), LandmarkId(goal as u32), robust).unwrap();
                    prop_assert_eq!(chain.is_some(), best.is_some());
                    if let (Some(chain), Some(best)) = (chain, best) {
                        let got = -rel.chain_reliability(&graph, &chain).ln();
                        prop_assert!((got - best).abs() <= 1e-9 * (1.0 + best.abs()), "pos {got} vs best {best}");
                    }
                }
            }
        }
    }

    // rsc is reproducible: the same seed gives the same chain, whatever was planned before.
    #[test]
    fn rsc_is_deterministic(q in recognitions(), seed in any::<u64>()) {
        let graph = LandmarkGraph::from_recognitions(&q).unwrap();
        let order = LedgerOrder::identity(graph.robots());
        let params = RscParams { shortcuts: 4, rounds: 2, seed };
        let mut a = Planner::new(graph.robots());
        let mut b = Planner::new(graph.robots());
        for start in 0..q.robots() {
            let g = LandmarkId(0);
            let first = a.rsc(&graph, &order, params, RobotId(start as u32), g, false).unwrap();
            // Planner b has planned something else in between.
            b.bfs(&graph, RobotId(0), g, true).unwrap();
            let second = b.rsc(&graph, &order, params, RobotId(start as u32), g, false).unwrap();
            prop_assert_eq!(first, second);
        }
    }
}

/// A line of robots 0 - 1 - 2 - ... where robot i and i+1 share landmark i, plus the goal seen
/// by the last robot.
fn line(n: usize) -> Recognitions {
    let rows = (0..n)
        .map(|i| {
            let mut row = vec![(LandmarkId(i as u32), 1.0)];
            if i > 0 {
                row.push((LandmarkId(i as u32 - 1), 1.0));
            }
            row
        })
        .collect();
    recognitions_of(n, n, rows)
}

// On a line, rsc's ledger-order DFS and bfs agree on the only route, and its landmarks are
// the line's.
#[test]
fn rsc_on_a_line() {
    let q = line(6);
    let graph = LandmarkGraph::from_recognitions(&q).unwrap();
    let mut planner = Planner::new(6);
    let order = LedgerOrder::identity(6);
    let chain = planner
        .rsc(
            &graph,
            &order,
            RscParams::default(),
            RobotId(0),
            LandmarkId(5),
            false,
        )
        .unwrap()
        .unwrap();
    assert_eq!(chain.robots, (0..6).map(RobotId).collect::<Vec<_>>());
    assert_eq!(chain.landmarks, (0..6).map(LandmarkId).collect::<Vec<_>>());
}

// rsc's shortcuts remove detours: a ledger order that sends the DFS around a long loop still
// ends up far shorter than the loop once refined with enough attempts.
#[test]
fn rsc_shortens_a_detour() {
    // Robots 0..8 on a ring: i and i+1 share landmark i (mod 8). Robot 0 also shares landmark
    // 100 with robot 7, which sees the goal 101. In ledger order robot 1 comes first, so the DFS
    // walks 0,1,2,...,7 (7 hops); one shortcut 0 -> 7 gives 1 hop.
    let n = 8;
    let mut rows: Vec<Vec<(LandmarkId, f64)>> = (0..n)
        .map(|i| {
            vec![
                (LandmarkId(i as u32), 1.0),
                (LandmarkId(((i + n - 1) % n) as u32), 1.0),
            ]
        })
        .collect();
    rows[0].push((LandmarkId(100), 1.0));
    rows[7].push((LandmarkId(100), 1.0));
    rows[7].push((LandmarkId(101), 1.0));
    let q = recognitions_of(n, 102, rows);
    let graph = LandmarkGraph::from_recognitions(&q).unwrap();
    let mut planner = Planner::new(n);
    let order = LedgerOrder::identity(n);
    let unrefined = RscParams {
        shortcuts: 1,
        rounds: 1,
        seed: 1,
    };
    let refined = RscParams {
        shortcuts: 200,
        rounds: 20,
        seed: 1,
    };
    let long = planner
        .rsc(
            &graph,
            &order,
            unrefined,
            RobotId(0),
            LandmarkId(101),
            false,
        )
        .unwrap()
        .unwrap();
    let short = planner
        .rsc(&graph, &order, refined, RobotId(0), LandmarkId(101), false)
        .unwrap()
        .unwrap();
    assert!(
        long.hops() >= 6,
        "the unrefined chain follows the ledger order: {:?}",
        long.robots
    );
    assert_eq!(short.hops(), 1, "{:?}", short.robots);
}

// pos routes around a robot with little stake when an equally short alternative exists,
// while bfs (which ignores stake) takes the low-id robot.
#[test]
fn pos_avoids_a_low_stake_robot() {
    // 0 -> {1, 2} -> 3 sees the goal. Robot 1 has lost its stake.
    let rows = vec![
        vec![(LandmarkId(0), 1.0), (LandmarkId(1), 1.0)],
        vec![(LandmarkId(0), 1.0), (LandmarkId(2), 1.0)],
        vec![(LandmarkId(1), 1.0), (LandmarkId(3), 1.0)],
        vec![
            (LandmarkId(2), 1.0),
            (LandmarkId(3), 1.0),
            (LandmarkId(4), 1.0),
        ],
    ];
    let q = recognitions_of(4, 5, rows);
    let graph = LandmarkGraph::from_recognitions(&q).unwrap();
    let stakes = [1.0, 0.01, 1.0, 1.0];
    let rel = Reliability::new(&graph, &stakes, &Alpha::OffDiagonalOnes).unwrap();
    let mut planner = Planner::new(4);
    let pos = planner
        .pos(&graph, &rel, RobotId(0), LandmarkId(4), false)
        .unwrap()
        .unwrap();
    assert_eq!(pos.robots, vec![RobotId(0), RobotId(2), RobotId(3)]);
    let bfs = planner
        .bfs(&graph, RobotId(0), LandmarkId(4), false)
        .unwrap()
        .unwrap();
    assert_eq!(bfs.robots, vec![RobotId(0), RobotId(1), RobotId(3)]);
    // And it accepts a longer route when that is what avoiding the robot takes.
    let stakes = [1.0, 1.0, 0.001, 1.0];
    let rel = Reliability::new(&graph, &stakes, &Alpha::OffDiagonalOnes).unwrap();
    let pos = planner
        .pos(&graph, &rel, RobotId(0), LandmarkId(4), false)
        .unwrap()
        .unwrap();
    assert_eq!(pos.robots, vec![RobotId(0), RobotId(1), RobotId(3)]);
}

// alpha counts: with equal stakes, pos prefers the helper the navigator has relied on.
#[test]
fn pos_prefers_proven_helpers() {
    let rows = vec![
        vec![(LandmarkId(0), 1.0), (LandmarkId(1), 1.0)],
        vec![(LandmarkId(0), 1.0), (LandmarkId(2), 1.0)],
        vec![(LandmarkId(1), 1.0), (LandmarkId(2), 1.0)],
    ];
    let q = recognitions_of(3, 3, rows);
    let graph = LandmarkGraph::from_recognitions(&q).unwrap();
    let mut alpha = vec![vec![0.0; 3]; 3];
    alpha[0][2] = 1.0;
    let rel = Reliability::new(&graph, &[1.0; 3], &Alpha::Dense(alpha)).unwrap();
    let mut planner = Planner::new(3);
    let chain = planner
        .pos(&graph, &rel, RobotId(0), LandmarkId(2), false)
        .unwrap()
        .unwrap();
    assert_eq!(chain.robots, vec![RobotId(0), RobotId(2)]);
    let e = graph.edge(0, 1).unwrap();
    assert!((rel.edge_cost(e, false) + ALPHA_FLOOR.ln()).abs() < 1e-12);
}

// A start that sees the goal gives robots = [start], landmarks = [goal]; a robot with no
// route gives None; ids out of range are errors, not panics.
#[test]
fn edge_cases() {
    let q = line(3);
    let graph = LandmarkGraph::from_recognitions(&q).unwrap();
    let inputs = PlanInputs::uniform(&graph);
    let mut planner = Planner::new(3);
    for kind in PlannerKind::ALL {
        let chain = planner
            .plan(&graph, &inputs, kind, false, RobotId(1), LandmarkId(0))
            .unwrap()
            .unwrap();
        assert_eq!(chain.robots, vec![RobotId(1)]);
        assert_eq!(chain.landmarks, vec![LandmarkId(0)]);
        assert!(
            planner
                .plan(&graph, &inputs, kind, false, RobotId(3), LandmarkId(0))
                .is_err()
        );
        assert!(
            planner
                .plan(&graph, &inputs, kind, false, RobotId(0), LandmarkId(3))
                .is_err()
        );
    }
    let isolated = recognitions_of(
        2,
        2,
        vec![vec![(LandmarkId(0), 1.0)], vec![(LandmarkId(1), 1.0)]],
    );
    let graph = LandmarkGraph::from_recognitions(&isolated).unwrap();
    let inputs = PlanInputs::uniform(&graph);
    for kind in PlannerKind::ALL {
        assert_eq!(
            planner
                .plan(&graph, &inputs, kind, true, RobotId(0), LandmarkId(1))
                .unwrap(),
            None
        );
    }
    assert!("dfs".parse::<PlannerKind>().is_err());
    assert!(
        RscParams {
            shortcuts: 0,
            rounds: 1,
            seed: 0
        }
        .validate()
        .is_err()
    );
}
