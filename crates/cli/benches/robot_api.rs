//! The robot API's latency on loopback, against real node processes (docs/benchmarks/robot_api.md):
//!
//! - **observe until final**: a robot's `observe` call, until the node's `events` publication
//!   names the transaction in a finalized block (p50, p99), and the `observe` reply alone;
//! - **plan**: a `plan` query to a random landmark on a team of 10, 100 and 1,000 robots whose
//!   every robot has an observation on the chain (p50, p99; the first query after a new block
//!   also builds the route graph, reported apart).
//!
//! Four nodes hold the stake; the other robots of the genesis are zero-stake robots whose
//! observations a feeder signs and gossips, as `navchain testnet` does. Ticks are 10 ms and a
//! block comes after 5 ticks (or 4096 transactions).
//!
//! Run: `cargo bench -p navchain-cli --bench robot_api` (optional args: team sizes, plan
//! queries, observes; defaults `10,100,1000 1000 100`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use navchain_consensus::{Message, NetMessage};
use navchain_ledger::crypto::Keypair;
use navchain_net::api::json::{
    FinalizedEvent, ObserveRequest, PlanReply, PlanRequest, RecognitionJson, StatusReply, Submitted,
};
use navchain_net::api::{ApiClient, ApiOp};
use navchain_net::{NetConfig, Transport};
use navchain_node::files::{self, TeamGenesis};
use navchain_node::testnet::{NodeProcess, Reports, World, spawn_node, wait_online};
use rand::{Rng, SeedableRng};

const NODES: usize = 4;
const TIMEOUT: Duration = Duration::from_secs(30);

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[rank.min(sorted.len() - 1)]
}

fn sorted(mut xs: Vec<f64>) -> Vec<f64> {
    xs.sort_by(f64::total_cmp);
    xs
}

struct Figures {
    robots: usize,
    observe_reply: Vec<f64>,
    observe_final: Vec<f64>,
    plan: Vec<f64>,
    plan_cold: Vec<f64>,
    found: usize,
    height: u64,
}

fn setup(dir: &Path, robots: usize) {
    let status = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args(["testnet", "--setup-only", "--nodes"])
        .arg(NODES.to_string())
        .arg("--robots")
        .arg(robots.to_string())
        .arg("--landmarks")
        .arg(robots.max(64).to_string())
        .args(["--tick-ms", "10", "--block-interval-ticks", "5"])
        .arg("--out")
        .arg(dir)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "testnet --setup-only failed");
}

fn endpoints(dir: &Path) -> Vec<String> {
    (0..NODES)
        .map(|i| {
            let text = std::fs::read_to_string(dir.join(format!("r{i}.toml"))).unwrap();
            let line = text
                .lines()
                .find(|l| l.starts_with("listen = [\"tcp/"))
                .unwrap();
            line.split('"').nth(1).unwrap().to_string()
        })
        .collect()
}

async fn measure(dir: &Path, robots: usize, queries: usize, observes: usize) -> Figures {
    let team = TeamGenesis::read(&dir.join("genesis.json")).unwrap();
    let keys: Vec<Keypair> = (0..robots)
        .map(|i| files::read_key_file(&dir.join(format!("r{i}.key"))).unwrap())
        .collect();
    let api = format!("unixsock-stream/{}", dir.join("r0.api.sock").display());
    let client = ApiClient::connect(&api, &team.team, "r0", TIMEOUT)
        .await
        .unwrap();
    let mut events = client.subscribe("events", 4096).await.unwrap();
    let feeder = Transport::open(NetConfig::new(&team.team, "feeder").connect(endpoints(dir)))
        .await
        .unwrap();
    wait_online(&feeder, NODES).await;

    // Every robot gets an observation on the chain: the node robots through their own API,
    // the zero-stake ones signed by the feeder.
    let mut world = World::new(7, keys, team.genesis.landmark_count);
    let hash = team.hash();
    for robot in NODES..robots {
        let tx = world.observe_tx(robot).unwrap();
        let bytes = NetMessage {
            team: hash,
            message: Message::Tx(tx),
        }
        .encode()
        .unwrap();
        feeder.publish_tx(bytes).await.unwrap();
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(robots as u64);
    let landmarks = team.genesis.landmark_count;
    let observe = |rng: &mut rand_chacha::ChaCha8Rng| ObserveRequest {
        recognitions: (0..8)
            .map(|k| {
                let landmark = (k * 7 + rng.gen_range(0..7)) % landmarks;
                (
                    landmark,
                    RecognitionJson {
                        landmark,
                        quality: 0.9,
                    },
                )
            })
            .collect::<BTreeMap<u32, RecognitionJson>>()
            .into_values()
            .collect(),
        pose: None,
    };
    for robot in 0..NODES {
        let api = format!(
            "unixsock-stream/{}",
            dir.join(format!("r{robot}.api.sock")).display()
        );
        let other = ApiClient::connect(&api, &team.team, &format!("r{robot}"), TIMEOUT)
            .await
            .unwrap();
        let _: Submitted = other
            .call_json(ApiOp::Observe, &observe(&mut rng), TIMEOUT)
            .await
            .unwrap()
            .unwrap();
        other.close().await;
    }
    // Wait until every robot's observation is final.
    let deadline = Instant::now() + TIMEOUT;
    let height = loop {
        let status: StatusReply = client
            .call_json(ApiOp::Status, &serde_json::json!({}), TIMEOUT)
            .await
            .unwrap()
            .unwrap();
        if status.robots.iter().all(|r| r.observed_tick.is_some()) {
            break status.finalized_height;
        }
        assert!(Instant::now() < deadline, "observations not final in time");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };

    // Plan queries on a quiet chain (the same state), then the cold ones after new blocks.
    let mut plan = Vec::with_capacity(queries);
    let mut found = 0;
    for _ in 0..queries {
        let request = PlanRequest {
            goal: rng.gen_range(0..landmarks),
            planner: "pos".into(),
            robust: false,
        };
        let clock = Instant::now();
        let reply: PlanReply = client
            .call_json(ApiOp::Plan, &request, TIMEOUT)
            .await
            .unwrap()
            .unwrap();
        plan.push(clock.elapsed().as_secs_f64() * 1e3);
        found += usize::from(reply.found);
    }

    // Observe until final (each waits for its block), and a cold plan after each block.
    let mut observe_reply = Vec::with_capacity(observes);
    let mut observe_final = Vec::with_capacity(observes);
    let mut plan_cold = Vec::with_capacity(observes);
    while events.try_recv().is_some() {}
    for _ in 0..observes {
        let request = observe(&mut rng);
        let clock = Instant::now();
        let submitted: Submitted = client
            .call_json(ApiOp::Observe, &request, TIMEOUT)
            .await
            .unwrap()
            .unwrap();
        observe_reply.push(clock.elapsed().as_secs_f64() * 1e3);
        loop {
            let bytes = events
                .recv_timeout(TIMEOUT)
                .await
                .expect("no finalized event in time");
            let event: FinalizedEvent = serde_json::from_slice(&bytes).unwrap();
            if event.txs.iter().any(|t| t.id == submitted.tx) {
                break;
            }
        }
        observe_final.push(clock.elapsed().as_secs_f64() * 1e3);
        let request = PlanRequest {
            goal: rng.gen_range(0..landmarks),
            planner: "pos".into(),
            robust: false,
        };
        let clock = Instant::now();
        let _: PlanReply = client
            .call_json(ApiOp::Plan, &request, TIMEOUT)
            .await
            .unwrap()
            .unwrap();
        plan_cold.push(clock.elapsed().as_secs_f64() * 1e3);
    }
    client.close().await;
    let _ = feeder.close().await;
    Figures {
        robots,
        observe_reply: sorted(observe_reply),
        observe_final: sorted(observe_final),
        plan: sorted(plan),
        plan_cold: sorted(plan_cold),
        found,
        height,
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let teams: Vec<usize> = args
        .first()
        .map(|a| a.split(',').map(|n| n.parse().unwrap()).collect())
        .unwrap_or_else(|| vec![10, 100, 1000]);
    let queries: usize = args.get(1).map_or(1000, |a| a.parse().unwrap());
    let observes: usize = args.get(2).map_or(100, |a| a.parse().unwrap());
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    println!(
        "robot API latency on loopback, {NODES} node processes, tick 10 ms, block after 5 ticks; {queries} plan queries, {observes} observes per team"
    );
    println!(
        "{:>7} {:>7} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12} {:>8}",
        "robots",
        "height",
        "observe p50",
        "observe p99",
        "final p50",
        "final p99",
        "plan p50",
        "plan p99",
        "cold p50",
        "found"
    );
    for robots in teams {
        let dir = tempfile::tempdir().unwrap();
        setup(dir.path(), robots);
        let reports: Reports = Arc::new(Mutex::new(vec![BTreeMap::new(); NODES]));
        let processes: Vec<NodeProcess> = (0..NODES)
            .map(|i| {
                spawn_node(
                    Path::new(env!("CARGO_BIN_EXE_navchain")),
                    i,
                    &dir.path().join(format!("r{i}.toml")),
                    &dir.path().join(format!("r{i}.log")),
                    &reports,
                )
                .unwrap()
            })
            .collect();
        let f = runtime.block_on(measure(dir.path(), robots, queries, observes));
        for process in processes {
            process.stop();
        }
        println!(
            "{:>7} {:>7} {:>10.2}ms {:>10.2}ms {:>10.1}ms {:>10.1}ms {:>10.2}ms {:>10.2}ms {:>10.2}ms {:>7.0}%",
            f.robots,
            f.height,
            percentile(&f.observe_reply, 50.0),
            percentile(&f.observe_reply, 99.0),
            percentile(&f.observe_final, 50.0),
            percentile(&f.observe_final, 99.0),
            percentile(&f.plan, 50.0),
            percentile(&f.plan, 99.0),
            percentile(&f.plan_cold, 50.0),
            100.0 * f.found as f64 / queries.max(1) as f64
        );
    }
    println!(
        "observe = the observe reply; final = observe until its block is final (the events publication); plan = a plan query on an unchanged chain; cold = the first plan query after a new block (builds the route graph); found = plan queries that found a route"
    );
}
