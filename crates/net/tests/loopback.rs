//! Two or three real Zenoh sessions on 127.0.0.1, explicit TCP endpoints, scouting off.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::time::{Duration, Instant};

use common::*;
use navchain_net::{LandmarkSeen, Position, TELEMETRY_SCHEMA_VERSION, Telemetry, Transport, keys};

const GRACE: Duration = Duration::from_millis(300);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn consensus_and_tx_reach_the_other_peer_in_order() {
    // Proves broadcast, direct and tx delivery between two sessions, in order, without echo.
    let (a, b) = pair().await;
    let mut b_consensus = b.subscribe_consensus(toy_decode).await.unwrap();
    let mut a_consensus = a.subscribe_consensus(toy_decode).await.unwrap();
    let mut a_tx = a.subscribe_tx(toy_decode).await.unwrap();

    let first = send_until_received(&mut b_consensus, || async {
        a.publish_consensus(toy_encode(b"hello")).await.unwrap();
    })
    .await;
    assert_eq!(first.from, "ra");
    assert_eq!(first.message, b"hello");
    drain(&mut b_consensus, GRACE).await;

    for i in 0u32..100 {
        a.publish_consensus(toy_encode(&i.to_le_bytes()))
            .await
            .unwrap();
    }
    let mut got = Vec::new();
    while got.len() < 100 {
        let received = b_consensus
            .recv_timeout(Duration::from_secs(5))
            .await
            .expect("a broadcast was lost");
        got.push(u32::from_le_bytes(received.message.try_into().unwrap()));
    }
    assert_eq!(got, (0..100).collect::<Vec<_>>());

    // A direct message reaches its addressee only.
    a.send_consensus_to("rb", toy_encode(b"for rb"))
        .await
        .unwrap();
    a.send_consensus_to("rc", toy_encode(b"for rc"))
        .await
        .unwrap();
    let direct = b_consensus
        .recv_timeout(Duration::from_secs(5))
        .await
        .unwrap();
    assert_eq!(direct.message, b"for rb");
    assert!(drain(&mut b_consensus, GRACE).await.is_empty());

    let tx = send_until_received(&mut a_tx, || async {
        b.publish_tx(toy_encode(b"tx1")).await.unwrap();
    })
    .await;
    assert_eq!(
        (tx.from.as_str(), tx.message.as_slice()),
        ("rb", &b"tx1"[..])
    );

    // a never hears its own broadcasts.
    assert!(drain(&mut a_consensus, GRACE).await.is_empty());
    assert!(b.stats().received >= 102);
    assert_eq!(b.stats().dropped_total(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversize_malformed_wrong_team_and_bad_keys_are_dropped_and_counted() {
    // Proves that each kind of bad inbound message is dropped, counted once, and does not stop
    // the next good message.
    let port_a = free_port();
    let port_b = free_port();
    let a = Transport::open(loopback_config("ra", port_a, &[]))
        .await
        .unwrap();
    let mut b_config = loopback_config("rb", port_b, &[port_a]);
    b_config.limits.consensus_bytes_max = 1024;
    let b = Transport::open(b_config).await.unwrap();
    let mut inbound = b.subscribe_consensus(toy_decode).await.unwrap();
    let key = keys::consensus_broadcast(TEAM, "ra");
    send_until_received(&mut inbound, || async {
        a.put_raw(&key, toy_encode(b"settle")).await.unwrap();
    })
    .await;
    drain(&mut inbound, GRACE).await;
    let before = b.stats();

    let at_bound = toy_encode(&vec![7u8; 1024 - 4]);
    let over_bound = toy_encode(&vec![7u8; 1024 - 3]);
    a.put_raw(&key, over_bound).await.unwrap();
    a.put_raw(&key, b"garbage".to_vec()).await.unwrap();
    a.put_raw(&key, Vec::new()).await.unwrap();
    a.put_raw(&key, vec![b'N', b'V', 1, b'X', 1, 2])
        .await
        .unwrap();
    let bad_robot_key = format!("{}/consensus/all/r+b", keys::team_prefix(TEAM));
    a.put_raw(&bad_robot_key, toy_encode(b"x")).await.unwrap();
    a.put_raw(&key, at_bound.clone()).await.unwrap();

    let good = inbound.recv_timeout(Duration::from_secs(5)).await.unwrap();
    assert_eq!(good.size_bytes, 1024);
    assert_eq!(good.message, at_bound[4..]);
    assert!(drain(&mut inbound, GRACE).await.is_empty());
    let after = b.stats();
    assert_eq!(after.dropped_oversize - before.dropped_oversize, 1);
    assert_eq!(after.dropped_malformed - before.dropped_malformed, 2);
    assert_eq!(after.dropped_wrong_team - before.dropped_wrong_team, 1);
    assert_eq!(after.dropped_bad_key - before.dropped_bad_key, 1);
    assert_eq!(after.received - before.received, 1);

    // An outbound message above the bound is refused at the sender.
    let err = b.publish_consensus(vec![0; 1025]).await.unwrap_err();
    assert!(err.to_string().contains("1025"), "{err}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panicking_decoder_counts_as_malformed() {
    // Proves that a decoder bug on hostile input neither crashes the transport nor stops delivery.
    let (a, b) = pair().await;
    let mut inbound = b
        .subscribe_tx(|bytes: &[u8]| {
            if bytes == b"boom" {
                panic!("decoder bug on purpose");
            }
            toy_decode(bytes)
        })
        .await
        .unwrap();
    send_until_received(&mut inbound, || async {
        a.publish_tx(toy_encode(b"settle")).await.unwrap();
    })
    .await;
    drain(&mut inbound, GRACE).await;
    let before = b.stats();
    a.publish_tx(b"boom".to_vec()).await.unwrap();
    a.publish_tx(toy_encode(b"after")).await.unwrap();
    let after_boom = inbound.recv_timeout(Duration::from_secs(5)).await.unwrap();
    assert_eq!(after_boom.message, b"after");
    assert_eq!(b.stats().dropped_malformed - before.dropped_malformed, 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn liveliness_reports_robots_coming_and_going() {
    // Proves that a declared token shows up in watch and in alive_robots, and that closing the
    // session reports the robot offline.
    let (a, b) = pair().await;
    let mut watch = b.watch_alive().await.unwrap();
    a.declare_alive().await.unwrap();
    a.declare_alive().await.unwrap(); // idempotent
    let online = watch.recv_timeout(SETTLE_TIMEOUT).await.unwrap();
    assert_eq!((online.robot.as_str(), online.online), ("ra", true));
    let start = Instant::now();
    let mut alive = Vec::new();
    while !alive.contains(&"ra".to_string()) && start.elapsed() < SETTLE_TIMEOUT {
        alive = b.alive_robots().await.unwrap();
    }
    assert_eq!(alive, ["ra"]);
    // A robot's own token counts too, as alive_robots documents.
    b.declare_alive().await.unwrap();
    let start = Instant::now();
    while alive.len() < 2 && start.elapsed() < SETTLE_TIMEOUT {
        alive = b.alive_robots().await.unwrap();
    }
    assert_eq!(alive, ["ra", "rb"]);
    let own = watch.recv_timeout(SETTLE_TIMEOUT).await.unwrap();
    assert_eq!((own.robot.as_str(), own.online), ("rb", true));

    a.close().await.unwrap();
    let offline = watch.recv_timeout(SETTLE_TIMEOUT).await.unwrap();
    assert_eq!((offline.robot.as_str(), offline.online), ("ra", false));
}

fn telemetry_of(robot: &str) -> Telemetry {
    Telemetry {
        schema: TELEMETRY_SCHEMA_VERSION,
        team: TEAM.to_string(),
        robot: robot.to_string(),
        public_key: "0f".repeat(32),
        position: Some(Position { x_m: 1.5, y_m: 2.0 }),
        landmarks: vec![LandmarkSeen {
            id: 3,
            quality: 0.75,
        }],
        finalized_height: 42,
        stake: 10.0,
        navigability: 0.5,
        timestamp_ms: 1,
        assist: Default::default(),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn telemetry_arrives_as_checked_json() {
    // Proves that telemetry round-trips between robots and that a robot cannot publish
    // telemetry under another robot's key.
    let (a, b) = pair().await;
    let mut inbound = b.subscribe_telemetry().await.unwrap();
    let sent = telemetry_of("ra");
    let got = send_until_received(&mut inbound, || async {
        a.publish_telemetry(&sent).await.unwrap();
    })
    .await;
    assert_eq!(got.message, sent);
    drain(&mut inbound, GRACE).await;

    let malformed_before = b.stats().dropped_malformed;
    let spoof = telemetry_of("ra").to_json().unwrap();
    a.put_raw(&keys::telemetry(TEAM, "rx"), spoof)
        .await
        .unwrap();
    assert!(drain(&mut inbound, GRACE).await.is_empty());
    assert_eq!(b.stats().dropped_malformed - malformed_before, 1);

    // The transport refuses to publish a document for another robot.
    assert!(a.publish_telemetry(&telemetry_of("rb")).await.is_err());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gossip_scouting_meshes_peers_that_share_only_a_seed() {
    // Proves that with gossip scouting on (the default) and multicast off, two robots that
    // were each told only a seed's endpoint still hear each other directly.
    let seed_port = free_port();
    let with_gossip = |robot: &str, port: u16, connect: &[u16]| {
        let mut config = loopback_config(robot, port, connect);
        config.gossip_scouting = true;
        config
    };
    let seed = Transport::open(with_gossip("seed", seed_port, &[]))
        .await
        .unwrap();
    let b = Transport::open(with_gossip("rb", free_port(), &[seed_port]))
        .await
        .unwrap();
    let c = Transport::open(with_gossip("rc", free_port(), &[seed_port]))
        .await
        .unwrap();
    let mut c_inbound = c.subscribe_consensus(toy_decode).await.unwrap();
    let got = send_until_received(&mut c_inbound, || async {
        b.publish_consensus(toy_encode(b"via gossip"))
            .await
            .unwrap();
    })
    .await;
    assert_eq!(
        (got.from.as_str(), got.message.as_slice()),
        ("rb", &b"via gossip"[..])
    );
    // The first message may have been relayed by the seed; with the seed gone, delivery
    // shows that b and c opened a direct link from the endpoints gossip told them.
    seed.close().await.unwrap();
    drain(&mut c_inbound, GRACE).await;
    let direct = send_until_received(&mut c_inbound, || async {
        b.publish_consensus(toy_encode(b"direct")).await.unwrap();
    })
    .await;
    assert_eq!(direct.message, b"direct");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_inbound_queue_is_bounded_in_bytes_and_gives_them_back() {
    // Proves that a queue nobody reads holds at most `inbound_queue_bytes_max` payload bytes
    // (a count of messages alone let one member queue 16,384 messages of 32 MiB), that what
    // does not fit is dropped as a full queue's, and that taking messages frees the budget.
    let (a, b) = pair_with_small_receiver(1_100, 4_400).await;
    let mut inbound = b.subscribe_consensus(toy_decode).await.unwrap();
    send_until_received(&mut inbound, || async {
        a.publish_consensus(toy_encode(b"settle")).await.unwrap();
    })
    .await;
    drain(&mut inbound, GRACE).await;
    assert_eq!(inbound.queued_bytes(), 0);

    let body = vec![7u8; 1_000];
    let size = toy_encode(&body).len();
    for _ in 0..20 {
        a.publish_consensus(toy_encode(&body)).await.unwrap();
    }
    tokio::time::sleep(GRACE).await;
    let held = inbound.queued_bytes();
    assert!(held <= 4_400 && held >= 4 * size, "{held} bytes queued");
    assert!(b.stats().dropped_queue_full >= 16, "{:?}", b.stats());
    assert_eq!(drain(&mut inbound, GRACE).await.len(), 4);
    assert_eq!(inbound.queued_bytes(), 0);

    // The budget is back: the next messages are queued again.
    let before = b.stats().dropped_queue_full;
    for _ in 0..3 {
        a.publish_consensus(toy_encode(&body)).await.unwrap();
    }
    assert_eq!(drain(&mut inbound, GRACE).await.len(), 3);
    assert_eq!(b.stats().dropped_queue_full, before);

    // A bound below the largest message is refused at open, naming the field.
    let mut config = loopback_config("rc", free_port(), &[]);
    config.limits.inbound_queue_bytes_max = 1_000;
    let err = Transport::open(config).await.err().unwrap().to_string();
    assert!(err.contains("inbound_queue_bytes_max"), "{err}");
}
