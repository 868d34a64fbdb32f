//! Hostile messages, to check that a node drops them and keeps finalizing: malformed bytes, an
//! oversize payload, a valid message of another team, and a vote whose signature is not its
//! voter's. They are sent the way an attacker on the team's network would: raw Zenoh puts on the
//! team's consensus and transaction keys.

use std::time::Duration;

use navchain_consensus::messages::SyncRequest;
use navchain_consensus::{Message, NetMessage};
use navchain_core::{Hash, RobotId};
use navchain_ledger::crypto::Keypair;
use navchain_ledger::tx::{Observe, Transaction, TxBody};
use navchain_ledger::votes::{SignedVote, Vote, VoteKind};
use navchain_net::{NetConfig, Transport, keys};

use crate::error::NodeError;
use crate::files::TeamGenesis;

/// The sender chunk the hostile messages use in their keys.
pub const ATTACKER: &str = "mallory";

/// How many of each kind were sent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Sent {
    pub malformed: u64,
    pub oversize: u64,
    pub wrong_team: u64,
    pub bad_signature: u64,
}

/// Sends `rounds` of each hostile message to the team of `team`, connecting to `endpoints`.
/// `height` is the height to aim votes at (a real one makes the attack plausible).
pub fn send_hostile(
    team: &TeamGenesis,
    endpoints: &[String],
    height: u64,
    rounds: u64,
    oversize_bytes: usize,
) -> Result<Sent, NodeError> {
    let (runtime, transport) = attacker(team, endpoints)?;
    runtime.block_on(async {
        let consensus = keys::consensus_broadcast(&team.team, ATTACKER);
        let tx_key = keys::tx(&team.team, ATTACKER);
        let team_hash = team.hash();
        let impostor = Keypair::from_seed([0x66; 32]);
        let mut sent = Sent::default();
        for round in 0..rounds {
            // Not an envelope at all, then an envelope cut short.
            transport
                .put_raw(&consensus, b"\x01garbage that is not a message".to_vec())
                .await?;
            let vote = forged_vote(height, round, &impostor);
            let good = NetMessage {
                team: team_hash,
                message: Message::Vote(vote),
            }
            .encode();
            if let Ok(bytes) = &good {
                transport
                    .put_raw(&consensus, bytes[..bytes.len() / 2].to_vec())
                    .await?;
            }
            sent.malformed += 2;
            transport
                .put_raw(&consensus, vec![0u8; oversize_bytes])
                .await?;
            transport
                .put_raw(&tx_key, vec![1u8; oversize_bytes])
                .await?;
            sent.oversize += 2;
            let other_team = Hash::of(b"another team");
            if let Ok(bytes) = (NetMessage {
                team: other_team,
                message: Message::Vote(vote),
            })
            .encode()
            {
                transport.put_raw(&consensus, bytes).await?;
                sent.wrong_team += 1;
            }
            let tx = Transaction {
                nonce: round,
                body: TxBody::Observe(Observe {
                    robot: RobotId(0),
                    tick: round,
                    recognitions: Vec::new(),
                }),
            }
            .sign(&impostor, None);
            if let Ok(bytes) = (NetMessage {
                team: other_team,
                message: Message::Tx(tx),
            })
            .encode()
            {
                transport.put_raw(&tx_key, bytes).await?;
                sent.wrong_team += 1;
            }
            if let Ok(bytes) = good {
                transport.put_raw(&consensus, bytes).await?;
                sent.bad_signature += 1;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let _ = transport.close().await;
        Ok(sent)
    })
}

/// A runtime and a transport on the team's network under the name [`ATTACKER`], connected to
/// `endpoints`, its connections given time to come up.
fn attacker(
    team: &TeamGenesis,
    endpoints: &[String],
) -> Result<(tokio::runtime::Runtime, Transport), NodeError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))?;
    let transport = runtime.block_on(async {
        let config = NetConfig::new(&team.team, ATTACKER).connect(endpoints.to_vec());
        let transport = Transport::open(config).await?;
        tokio::time::sleep(Duration::from_millis(1_000)).await;
        Ok::<_, NodeError>(transport)
    })?;
    Ok((runtime, transport))
}

/// The sync-request flood of issue 15: for each of `names` made-up robot names
/// (`r<1000+i>`), one request for every block from height 1, sent on that name's consensus key.
/// Half carry a replay of a request `replayed` really signed (its robot asked once; an attacker
/// copies the bytes), half a request an impostor signed for a robot that does not exist. A node
/// answers the replays to their signer at most once per retry period, whatever name they came
/// under, and drops the rest as badly signed. Returns how many requests were sent.
pub fn send_sync_flood(
    team: &TeamGenesis,
    endpoints: &[String],
    replayed: (&Keypair, RobotId),
    names: u64,
) -> Result<u64, NodeError> {
    let (runtime, transport) = attacker(team, endpoints)?;
    runtime.block_on(async {
        let team_hash = team.hash();
        let impostor = Keypair::from_seed([0x67; 32]);
        let envelope = |request: SyncRequest| {
            NetMessage {
                team: team_hash,
                message: Message::SyncRequest(request),
            }
            .encode()
            .map_err(|e| NodeError::Runtime(format!("encoding a sync request: {e}")))
        };
        let replay = envelope(SyncRequest::sign(1, replayed.1, replayed.0))?;
        let mut sent = 0;
        for i in 0..names {
            let name = format!("r{}", 1_000 + i);
            let key = keys::consensus_broadcast(&team.team, &name);
            let bytes = if i % 2 == 0 {
                replay.clone()
            } else {
                let fake = RobotId(u32::try_from(1_000 + i).unwrap_or(u32::MAX));
                envelope(SyncRequest::sign(1, fake, &impostor))?
            };
            transport.put_raw(&key, bytes).await?;
            sent += 1;
        }
        let _ = transport.close().await;
        Ok(sent)
    })
}

/// A precommit for a made-up block, claiming to be robot 1's but signed by `impostor`.
fn forged_vote(height: u64, round: u64, impostor: &Keypair) -> SignedVote {
    Vote {
        kind: VoteKind::Precommit,
        height,
        round: u32::try_from(round).unwrap_or(u32::MAX),
        block: Some(Hash::of(b"a block nobody proposed")),
        voter: RobotId(1),
    }
    .sign(impostor)
}
