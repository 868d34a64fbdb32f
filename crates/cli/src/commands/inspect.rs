//! `navchain inspect --store PATH` or `navchain inspect --chain chain.jsonl`: prints heights and
//! hashes and verifies the file.
//!
//! For a store, opening it (read-only: the file is never changed, and a running node's store can
//! be read) verifies every page and record checksum and every parent link; then each block is
//! decoded and its hash recomputed, and with `--genesis` the whole chain is replayed (every
//! certificate and block checked against the state). `--repair` first opens it for writing, so
//! that a store whose node was killed is repaired, and says whether it was. For a `chain.jsonl`, each line's `hash` is
//! recomputed as blake3 of its `header_bytes`, and the `parent` links are followed.

use std::path::{Path, PathBuf};

use navchain_core::Hash;
use navchain_node::{TeamGenesis, chain};
use navchain_store::Store;

use crate::CliError;

#[derive(clap::Args)]
pub struct InspectArgs {
    /// A node's redb store.
    #[arg(long, conflicts_with = "chain")]
    pub store: Option<PathBuf>,
    /// An exported chain.jsonl.
    #[arg(long)]
    pub chain: Option<PathBuf>,
    /// With --store: the team's genesis file, to replay and check the whole chain.
    #[arg(long)]
    pub genesis: Option<PathBuf>,
    /// Print only the summary, not one line per block.
    #[arg(long)]
    pub quiet: bool,
    /// With --store: open the store for writing first, so that redb repairs a store whose node
    /// was killed, and say whether it did. Without it the store is opened read-only and never
    /// changed.
    #[arg(long)]
    pub repair: bool,
}

pub fn run(args: InspectArgs) -> Result<(), CliError> {
    // Never silently ignored (issue 15): a chain.jsonl names its genesis hash itself.
    if args.store.is_none() {
        for (given, flag) in [
            (args.genesis.is_some(), "--genesis"),
            (args.repair, "--repair"),
        ] {
            if given {
                return Err(CliError::input(format!(
                    "inspect: {flag} works on a node store and needs --store; a chain.jsonl is checked on its own"
                )));
            }
        }
    }
    match (&args.store, &args.chain) {
        (Some(store), _) => inspect_store(store, &args),
        (None, Some(chain)) => inspect_jsonl(chain, args.quiet),
        (None, None) => Err(CliError::input(
            "inspect: give --store PATH or --chain FILE",
        )),
    }
}

fn inspect_store(path: &Path, args: &InspectArgs) -> Result<(), CliError> {
    if args.repair {
        let store = Store::open(path).map_err(CliError::store)?;
        println!(
            "{}: {}",
            path.display(),
            if store.repaired() {
                "was not closed cleanly; repaired from its last commit"
            } else {
                "closed cleanly; nothing to repair"
            }
        );
    }
    let store = Store::open_read_only(path).map_err(CliError::store)?;
    let report = store.verify().map_err(CliError::store)?;
    let mut txs_total = 0usize;
    for height in 1..=report.tip.height {
        let certified = chain::read_certified(&store, height)
            .map_err(CliError::run)?
            .ok_or_else(|| CliError::run(format!("{}: block {height} missing", path.display())))?;
        txs_total += certified.block.txs.len();
        if !args.quiet {
            println!(
                "height={height} hash={} parent={} round={} txs={} votes={}",
                certified.block.hash(),
                certified.block.header.parent,
                certified.block.header.round,
                certified.block.txs.len(),
                certified.certificate.votes.len()
            );
        }
    }
    if let Some(genesis) = &args.genesis {
        let team = TeamGenesis::read(genesis).map_err(CliError::input)?;
        if store.anchor().hash != team.hash() {
            return Err(CliError::input(format!(
                "{}: store belongs to genesis {}, not {}",
                path.display(),
                store.anchor().hash,
                team.hash()
            )));
        }
        chain::replay(&store, &team).map_err(CliError::run)?;
        println!(
            "replayed {} blocks from genesis: every certificate and block valid",
            report.tip.height
        );
    }
    println!(
        "store {}: {} blocks, {} certificates, {} snapshots, {} transactions, tip {}:{}, checksums and links verified",
        path.display(),
        report.blocks,
        report.certificates,
        report.snapshots,
        txs_total,
        report.tip.height,
        report.tip.hash
    );
    Ok(())
}

fn inspect_jsonl(path: &PathBuf, quiet: bool) -> Result<(), CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    let mut previous: Option<(u64, String)> = None;
    let mut count = 0u64;
    for (index, line) in text.lines().enumerate() {
        let at = |what: &str| format!("{}:{}: {what}", path.display(), index + 1);
        if line.trim().is_empty() {
            continue;
        }
        let value: serde_json::Value =
            serde_json::from_str(line).map_err(|e| CliError::input(at(&e.to_string())))?;
        let field = |name: &str| {
            value
                .get(name)
                .ok_or_else(|| CliError::input(at(&format!("missing field {name}"))))
        };
        let height = field("height")?
            .as_u64()
            .ok_or_else(|| CliError::input(at("height is not a number")))?;
        let hash = field("hash")?
            .as_str()
            .ok_or_else(|| CliError::input(at("hash is not a string")))?
            .to_string();
        let parent = field("parent")?
            .as_str()
            .ok_or_else(|| CliError::input(at("parent is not a string")))?
            .to_string();
        let header_hex = field("header_bytes")?
            .as_str()
            .ok_or_else(|| CliError::input(at("header_bytes is not a string")))?;
        let header =
            hex::decode(header_hex).map_err(|_| CliError::input(at("header_bytes is not hex")))?;
        let computed = Hash::of(&header).to_hex();
        if computed != hash {
            return Err(CliError::run(at(&format!(
                "hash {hash} but blake3(header_bytes) is {computed}"
            ))));
        }
        if let Some((previous_height, previous_hash)) = &previous
            && (height != previous_height + 1 || parent != *previous_hash)
        {
            return Err(CliError::run(at(&format!(
                "height {height} parent {parent} does not follow height {previous_height} hash {previous_hash}"
            ))));
        }
        if !quiet {
            println!("height={height} hash={hash} parent={parent}");
        }
        previous = Some((height, hash));
        count += 1;
    }
    println!(
        "chain {}: {count} blocks, every hash and parent link verified",
        path.display()
    );
    Ok(())
}
