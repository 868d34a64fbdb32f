//! A node tells the sender of every transaction it refuses why (docs/NETWORK.md section 5a):
//! a client on the team network publishes transactions to a team whose mempools hold 16 (40 of
//! them in batches of 16, kind 7), one far ahead of its nonce and one badly signed, and hears
//! each refusal on its `refused` key, with the transaction's id, author, nonce and reason.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;

use navchain_consensus::{Message, NetMessage, TxBatch};
use navchain_core::RobotId;
use navchain_ledger::codec::Encode;
use navchain_ledger::tx::{Observe, SignedTx, Transaction, TxBody};
use navchain_net::{NetConfig, Refusals, Transport};
use navchain_node::{NodeConfig, TeamGenesis, files};
use node_support::Team;

const CAPACITY: usize = 16;

fn observe(team: &Team, robot: u32, nonce: u64) -> SignedTx {
    let key = files::read_key_file(&team.dir.join(format!("r{robot}.key"))).unwrap();
    Transaction {
        nonce,
        body: TxBody::Observe(Observe {
            robot: RobotId(robot),
            tick: nonce,
            recognitions: Vec::new(),
        }),
    }
    .sign(&key, None)
}

fn hex(id: navchain_core::Hash) -> String {
    id.0.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn a_node_tells_the_sender_why_it_refused_each_transaction() {
    let dir = tempfile::tempdir().unwrap();
    // Blocks only every 400 ticks (4 s) unless B = 4096 wait: the pools stay full meanwhile.
    let mut team = Team::setup_with(
        &dir.path().join("tn"),
        4,
        &[
            "--mempool-capacity",
            &CAPACITY.to_string(),
            "--block-interval-ticks",
            "400",
        ],
    );
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 1, Duration::from_secs(60));
    let config = NodeConfig::read(&team.config(0)).unwrap();
    let genesis = TeamGenesis::read(&config.genesis_file).unwrap();
    let team_hash = genesis.hash();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .unwrap();
    // 40 robots' first Observe (robots 4.. hold no stake but may submit), one far ahead of its
    // robot's nonce, one whose signature is another robot's.
    let mut sent: Vec<SignedTx> = (4..44).map(|robot| observe(&team, robot, 0)).collect();
    let ahead = observe(&team, 50, 1_000);
    let mut forged = observe(&team, 51, 0);
    forged.signatures = observe(&team, 52, 0).signatures;
    let heard = runtime.block_on(async {
        let client = Transport::open(
            NetConfig::new(&genesis.team, "client").connect(config.net.listen.clone()),
        )
        .await
        .unwrap();
        let mut refused_in = client.subscribe_refusals().await.unwrap();
        tokio::time::sleep(Duration::from_millis(1_500)).await;
        // The 40 in batches (kind 7), the last two alone (kind 6): a node refuses each
        // transaction of a batch on its own.
        let bytes: Vec<Vec<u8>> = sent.iter().map(SignedTx::to_bytes).collect();
        let slices: Vec<&[u8]> = bytes.iter().map(Vec::as_slice).collect();
        for batch in TxBatch::envelopes(&team_hash, &slices, 16) {
            assert_eq!(batch[33], 7);
            client.publish_tx(batch).await.unwrap();
        }
        for tx in [&ahead, &forged] {
            let bytes = NetMessage {
                team: team_hash,
                message: Message::Tx(tx.clone()),
            }
            .encode()
            .unwrap();
            client.publish_tx(bytes).await.unwrap();
        }
        let mut heard: Vec<Refusals> = Vec::new();
        while let Some(received) = refused_in.recv_timeout(Duration::from_secs(3)).await {
            heard.push(received.message);
        }
        heard
    });
    sent.push(ahead.clone());
    sent.push(forged.clone());
    let ids: BTreeMap<String, &SignedTx> = sent.iter().map(|tx| (hex(tx.id()), tx)).collect();
    // Per node, what it refused and why.
    let mut by_node: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for doc in &heard {
        assert_eq!(doc.team, genesis.team);
        for r in &doc.refused {
            let tx = ids
                .get(&r.tx)
                .unwrap_or_else(|| panic!("refusal of a transaction never sent: {r:?}"));
            assert_eq!(r.author, Some(tx.tx.author().0), "{r:?}");
            assert_eq!(r.nonce, Some(tx.tx.nonce), "{r:?}");
            assert!(!r.detail.is_empty());
            by_node
                .entry(doc.node.clone())
                .or_default()
                .insert(r.tx.clone(), r.reason.clone());
        }
    }
    // Node 0, which the client reached, refused the nonce far ahead, the forged signature, and
    // every Observe past its pool's capacity as `mempool_full`.
    let node0 = by_node
        .get("r0")
        .unwrap_or_else(|| panic!("r0 refused nothing: {heard:?}"));
    assert_eq!(node0[&hex(ahead.id())], "future_nonce");
    assert_eq!(node0[&hex(forged.id())], "bad_signature");
    let full: BTreeSet<&String> = node0
        .iter()
        .filter(|(_, reason)| *reason == "mempool_full")
        .map(|(id, _)| id)
        .collect();
    // At least those past the capacity (a node's own transactions may share its pool).
    assert!(full.len() >= 40 - CAPACITY, "{node0:?}");
    assert_eq!(node0.len(), full.len() + 2, "{node0:?}");
    for doc in &heard {
        assert_eq!(doc.unlisted, 0);
    }
    runtime.block_on(async { tokio::time::sleep(Duration::from_millis(100)).await });
    let stopped = team.stop_all();
    assert!(stopped.iter().all(|clean| *clean), "{stopped:?}");
    // The node counted what it sent: its last `net` line.
    let log = std::fs::read_to_string(team.log(0)).unwrap();
    let last = log.lines().rfind(|l| l.starts_with("net ")).unwrap();
    let stats: serde_json::Value = serde_json::from_str(&last["net ".len()..]).unwrap();
    assert_eq!(stats["refusals_sent"], node0.len() as u64, "{stats}");
    assert_eq!(stats["refusals_lost"], 0, "{stats}");
}
