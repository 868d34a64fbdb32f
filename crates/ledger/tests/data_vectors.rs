//! Test vectors printed in docs/FORMAT.md: if an encoding changes, this test fails until the
//! document is updated with it.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId};
use navchain_ledger::block::Header;
use navchain_ledger::codec::Encode;
use navchain_ledger::crypto::{Keypair, Namespace, signed_message};
use navchain_ledger::merkle::merkle_root;
use navchain_ledger::tx::{Observe, Transaction, TxBody};
use navchain_ledger::votes::{Vote, VoteKind};

fn vector() -> (String, String, String, String, String, String) {
    let key = Keypair::from_seed([1; 32]);
    let stx = Transaction {
        nonce: 3,
        body: TxBody::Observe(Observe {
            robot: RobotId(2),
            tick: 100,
            recognitions: vec![Recognition::new(LandmarkId(7), Quality(9500))],
        }),
    }
    .sign(&key, None);
    let tx_bytes = stx.tx.to_bytes();
    let header = Header {
        version: 1,
        height: 1,
        parent: Hash([0xaa; 32]),
        round: 0,
        proposer: RobotId(2),
        tx_root: merkle_root(&[stx.id()]),
        state_root: Hash([0xbb; 32]),
        timestamp: 5,
    };
    (
        key.public().to_hex(),
        hex::encode(&tx_bytes),
        hex::encode(signed_message(Namespace::Tx, &tx_bytes)),
        stx.signatures[0].to_hex(),
        stx.id().to_hex(),
        format!(
            "{} {}",
            hex::encode(header.to_bytes()),
            header.hash().to_hex()
        ),
    )
}

// Proves the encodings and hashes match the worked example in docs/FORMAT.md.
#[test]
fn format_md_vectors() {
    let (public_key, tx, message, signature, id, header) = vector();
    println!(
        "public_key {public_key}\ntx {tx}\nmessage {message}\nsignature {signature}\nid {id}\nheader {header}"
    );
    let doc = include_str!("../../../docs/FORMAT.md");
    for value in [&public_key, &tx, &message, &signature, &id] {
        assert!(doc.contains(value.as_str()), "docs/FORMAT.md lacks {value}");
    }
    for part in header.split(' ') {
        assert!(doc.contains(part), "docs/FORMAT.md lacks {part}");
    }
    // Sizes the document states.
    assert_eq!(header.split(' ').next().unwrap().len(), 2 * 121);
    let config = navchain_ledger::config::LedgerConfig::default().to_bytes();
    assert_eq!(config.len(), 85);
    assert!(
        doc.contains("(85 bytes;"),
        "docs/FORMAT.md states the config size"
    );
    // Vote sizes and the block hash offset in a signed precommit (section 7).
    let vote = Vote {
        kind: VoteKind::Precommit,
        height: 9,
        round: 2,
        block: Some(Hash([0xcd; 32])),
        voter: RobotId(4),
    };
    assert_eq!(vote.to_bytes().len(), 51);
    let nil = Vote {
        block: None,
        ..vote
    };
    assert_eq!(nil.to_bytes().len(), 19);
    let signed = signed_message(Namespace::Vote, &vote.to_bytes());
    assert_eq!(&signed[30..62], &[0xcd; 32]);
    for ns in Namespace::ALL {
        let row = format!("`{}` | {}", hex::encode(ns.tag()), ns.tag().len());
        assert!(doc.contains(&row), "docs/FORMAT.md lacks the tag row {row}");
    }
}
