//! chain.jsonl lines written without a JSON value tree (`block_line_with`, `Exporter::line`)
//! are byte for byte the text of the JSON value (`block_json(..).to_string()`), for every kind
//! of transaction, whatever order a host renders the transaction texts in.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_ledger::export::{Exporter, block_json, block_line};
use navchain_ledger::tx::{ContradictedClaim, NavResult};

#[test]
fn written_lines_are_the_json_values_text() {
    let genesis_state = state(4, 10);
    let mut s = genesis_state.clone();
    let batches = vec![
        vec![
            observe(0, 0, 1, &[(1, 9000), (3, 4000)]),
            observe(1, 0, 1, &[(1, 5_000), (3, 10_000)]),
            observe(3, 0, 1, &[]),
        ],
        vec![
            assist(1, 0, 1, &[3]),
            assist(0, 1, 1, &[1, 3]),
            observe(2, 0, 2, &[(9, 1)]),
        ],
        vec![
            nav(0, 2, 9, &[1], &[3], NavResult::Reached),
            nav(
                3,
                1,
                9,
                &[1],
                &[3],
                NavResult::Failed {
                    hop: 0,
                    contradicted: Some(ContradictedClaim {
                        claimant: r(1),
                        landmark: l(3),
                    }),
                },
            ),
        ],
    ];
    let mut exporter = Exporter::new(genesis_state.clone());
    let mut reversed = Exporter::new(genesis_state);
    let mut kinds = 0;
    for txs in batches {
        let txs: Vec<_> = txs.into_iter().map(|tx| checked(&s, tx)).collect();
        let block = s.propose_block(0, r(2), s.last_timestamp() + 3, txs);
        assert!(!block.txs.is_empty());
        kinds += block.txs.len();
        let committee = s.committee().clone();
        let value = block_json(&block, None, &committee, |robot| s.public_key(robot)).unwrap();
        let line = block_line(&block, None, &committee, |robot| s.public_key(robot)).unwrap();
        assert_eq!(line, value.to_string(), "height {}", block.height());
        // Through the exporter (no certificate), rendered in order and in reverse.
        let exported = exporter.line(&block, None).unwrap();
        let backwards = reversed
            .line_with(&block, None, &|count, text| {
                let mut texts: Vec<_> = (0..count).rev().map(text).collect();
                texts.reverse();
                texts
            })
            .unwrap();
        assert_eq!(exported, value.to_string());
        assert_eq!(backwards, exported);
        s.apply_block(&block).unwrap();
    }
    assert_eq!(kinds, 8, "every transaction made it into a block");
}
