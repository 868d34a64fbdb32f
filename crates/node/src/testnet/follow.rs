//! Follows the finalized chain while a load test runs, through one node's robot API at a time:
//! its `blocks` publication, with the `block` query filling any gap and polling when the
//! publication is quiet. When that node is restarted (its epoch changes), stops answering, or
//! finalizes nothing for [`FOLLOW_QUIET_MS`], the follower moves to the next node. What it
//! follows is only what the load generator needs to decide what to send again; the figures of
//! the run are counted on the stores at the end.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::codec::from_bytes;
use navchain_ledger::tx::TxBody;
use navchain_net::api::json::BlockRequest;
use navchain_net::api::{ApiAnswer, ApiClient, ApiFeed, ApiOp};
use tokio::sync::mpsc;
use tokio::time::Instant;

/// Finalized blocks waiting for the load generator before the follower waits.
pub const FOLLOW_QUEUE_BLOCKS: usize = 4_096;
/// Publications a feed holds before it drops (a gap the `block` query fills).
const FEED_CAPACITY: usize = 1_024;
/// How long the follower waits for a node's API to open (it may be starting).
const CONNECT_WAIT: Duration = Duration::from_secs(5);
/// How long one `block` query waits.
const CALL_TIMEOUT: Duration = Duration::from_secs(2);
/// How long the follower waits for a publication before it asks for the next block itself.
const POLL_MS: u64 = 200;
/// A node that finalizes nothing for this long is left for the next one.
pub const FOLLOW_QUIET_MS: u64 = 3_000;

/// A finalized block's accepted-transaction keys: `(author, nonce)`, Evidence left out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FinalBlock {
    pub height: u64,
    pub txs: Vec<(u32, u64)>,
}

/// One node's robot API, as the follower reaches it.
#[derive(Debug, Clone)]
pub struct ApiTarget {
    pub endpoint: String,
    pub robot: String,
}

/// The follower task's handle: its blocks, and the switches that steer it.
pub struct Follower {
    pub blocks: mpsc::Receiver<FinalBlock>,
    stop: Arc<AtomicBool>,
    /// Bumped by the load generator each time it restarts a node.
    epochs: Arc<Vec<AtomicU64>>,
}

impl Follower {
    /// Starts following on `runtime`, from height 1.
    pub fn start(
        runtime: &tokio::runtime::Runtime,
        team: String,
        targets: Vec<ApiTarget>,
    ) -> Follower {
        let (sender, blocks) = mpsc::channel(FOLLOW_QUEUE_BLOCKS);
        let stop = Arc::new(AtomicBool::new(false));
        let epochs: Arc<Vec<AtomicU64>> =
            Arc::new(targets.iter().map(|_| AtomicU64::new(0)).collect());
        runtime.spawn(follow(
            team,
            targets,
            sender,
            Arc::clone(&stop),
            Arc::clone(&epochs),
        ));
        Follower {
            blocks,
            stop,
            epochs,
        }
    }

    /// Node `node` was restarted: if the follower reads it, it reconnects elsewhere.
    pub fn restarted(&self, node: usize) {
        if let Some(epoch) = self.epochs.get(node) {
            epoch.fetch_add(1, Ordering::Relaxed);
        }
    }

    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

impl Drop for Follower {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The keys of a certified block's transactions.
fn final_block(certified: &CertifiedBlock) -> FinalBlock {
    FinalBlock {
        height: certified.block.height(),
        txs: certified
            .block
            .txs
            .iter()
            .filter(|stx| !matches!(stx.tx.body, TxBody::Evidence(_)))
            .map(|stx| (stx.tx.author().0, stx.tx.nonce))
            .collect(),
    }
}

async fn fetch(client: &ApiClient, height: u64) -> Result<Option<CertifiedBlock>, ()> {
    let payload = serde_json::to_vec(&BlockRequest { height }).map_err(|_| ())?;
    match client.call(ApiOp::Block, payload, CALL_TIMEOUT).await {
        Ok(ApiAnswer::Ok(bytes)) => from_bytes::<CertifiedBlock>(&bytes)
            .map(Some)
            .map_err(|_| ()),
        // Not final there yet.
        Ok(ApiAnswer::Err(_)) => Ok(None),
        Err(_) => Err(()),
    }
}

async fn follow(
    team: String,
    targets: Vec<ApiTarget>,
    sender: mpsc::Sender<FinalBlock>,
    stop: Arc<AtomicBool>,
    epochs: Arc<Vec<AtomicU64>>,
) {
    let mut next = 1u64;
    let mut node = 0usize;
    while !stop.load(Ordering::Relaxed) && !targets.is_empty() {
        let target = &targets[node % targets.len()];
        let epoch = epochs[node % targets.len()].load(Ordering::Relaxed);
        if let Ok(client) =
            ApiClient::connect(&target.endpoint, &team, &target.robot, CONNECT_WAIT).await
        {
            if let Ok(feed) = client.subscribe("blocks", FEED_CAPACITY).await {
                let reading = Reading {
                    client: &client,
                    feed,
                    sender: &sender,
                    stop: &stop,
                    epoch: (&epochs[node % targets.len()], epoch),
                };
                if reading.run(&mut next).await.is_err() {
                    return;
                }
            }
            client.close().await;
        }
        node += 1;
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

struct Reading<'a> {
    client: &'a ApiClient,
    feed: ApiFeed,
    sender: &'a mpsc::Sender<FinalBlock>,
    stop: &'a AtomicBool,
    epoch: (&'a AtomicU64, u64),
}

impl Reading<'_> {
    /// Follows this node until it is restarted, fails or goes quiet (`Ok`), or the load
    /// generator is gone (`Err`).
    async fn run(mut self, next: &mut u64) -> Result<(), ()> {
        let mut last_progress = Instant::now();
        loop {
            if self.stop.load(Ordering::Relaxed)
                || self.epoch.0.load(Ordering::Relaxed) != self.epoch.1
                || last_progress.elapsed() > Duration::from_millis(FOLLOW_QUIET_MS)
            {
                return Ok(());
            }
            let published = self
                .feed
                .recv_timeout(Duration::from_millis(POLL_MS))
                .await
                .and_then(|bytes| from_bytes::<CertifiedBlock>(&bytes).ok());
            let upto = match &published {
                Some(certified) => certified.block.height(),
                // Quiet: ask for the next block ourselves.
                None => *next,
            };
            while *next < upto || (published.is_none() && *next == upto) {
                match fetch(self.client, *next).await {
                    Ok(Some(certified)) => self.deliver(&certified, next).await?,
                    Ok(None) => break,
                    Err(()) => return Ok(()),
                }
                last_progress = Instant::now();
            }
            if let Some(certified) = published
                && certified.block.height() == *next
            {
                self.deliver(&certified, next).await?;
                last_progress = Instant::now();
            }
        }
    }

    async fn deliver(&self, certified: &CertifiedBlock, next: &mut u64) -> Result<(), ()> {
        self.sender
            .send(final_block(certified))
            .await
            .map_err(|_| ())?;
        *next += 1;
        Ok(())
    }
}
