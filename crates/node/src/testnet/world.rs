//! The small world a load test feeds from: robots random-walking in a square among fixed
//! landmarks, recognizing those within range, each transaction signed by its author with the
//! next nonce.

use navchain_core::{LandmarkId, Quality, Recognition, RobotId};
use navchain_ledger::crypto::Keypair;
use navchain_ledger::tx::{Assist, Observe, SignedTx, Transaction, TxBody};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{ASSIST_PERCENT, RANGE_M, WORLD_SIZE_M};

/// A small world: robots walking at random among fixed landmarks, seeing those within range.
pub struct World {
    rng: ChaCha8Rng,
    robots: Vec<(f64, f64)>,
    landmarks: Vec<(f64, f64)>,
    keys: Vec<Keypair>,
    nonces: Vec<u64>,
    next_author: usize,
    tick: u64,
}

impl World {
    pub fn new(seed: u64, keys: Vec<Keypair>, landmarks: u32) -> World {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let point = |rng: &mut ChaCha8Rng| {
            (
                rng.gen_range(0.0..WORLD_SIZE_M),
                rng.gen_range(0.0..WORLD_SIZE_M),
            )
        };
        let robots = (0..keys.len()).map(|_| point(&mut rng)).collect();
        let landmarks = (0..landmarks).map(|_| point(&mut rng)).collect();
        let nonces = vec![0; keys.len()];
        World {
            rng,
            robots,
            landmarks,
            keys,
            nonces,
            next_author: 0,
            tick: 0,
        }
    }

    /// Moves every robot a step (a random walk, kept inside the world).
    pub fn step(&mut self) {
        self.tick += 1;
        for robot in &mut self.robots {
            let dx = self.rng.gen_range(-2.0..2.0);
            let dy = self.rng.gen_range(-2.0..2.0);
            robot.0 = (robot.0 + dx).clamp(0.0, WORLD_SIZE_M);
            robot.1 = (robot.1 + dy).clamp(0.0, WORLD_SIZE_M);
        }
    }

    /// Landmarks robot `i` recognizes, sorted, with quality falling off with distance.
    fn recognitions(&self, i: usize) -> Vec<Recognition> {
        let (x, y) = self.robots[i];
        self.landmarks
            .iter()
            .enumerate()
            .filter_map(|(k, (lx, ly))| {
                let distance = ((lx - x).powi(2) + (ly - y).powi(2)).sqrt();
                if distance > RANGE_M {
                    return None;
                }
                let quality = Quality::from_f64((1.0 - distance / RANGE_M).clamp(0.05, 1.0))?;
                Some(Recognition::new(
                    LandmarkId(u32::try_from(k).ok()?),
                    quality,
                ))
            })
            .collect()
    }

    /// An `Observe` of robot `author`'s recognitions now, signed with its next nonce.
    pub fn observe_tx(&mut self, author: usize) -> Option<SignedTx> {
        let key = self.keys.get(author)?;
        let nonce = self.nonces[author];
        self.nonces[author] += 1;
        let tx = Transaction {
            nonce,
            body: TxBody::Observe(Observe {
                robot: RobotId(u32::try_from(author).ok()?),
                tick: self.tick,
                recognitions: self.recognitions(author),
            }),
        };
        Some(tx.sign(key, None))
    }

    /// The next transaction, signed: authors in turn, so every author's nonces stay close to the
    /// chain's; an `Assist` when the author shares a landmark with a random teammate, else an
    /// `Observe`. Returns the author, its nonce and the transaction.
    pub fn next_tx(&mut self) -> (u32, u64, SignedTx) {
        let author = self.next_author;
        self.next_author = (self.next_author + 1) % self.keys.len();
        let nonce = self.nonces[author];
        self.nonces[author] += 1;
        let author_id = u32::try_from(author).unwrap_or(u32::MAX);
        let mine = self.recognitions(author);
        if self.keys.len() > 1 && self.rng.gen_range(0..100) < ASSIST_PERCENT {
            let mut helped = self.rng.gen_range(0..self.keys.len() - 1);
            if helped >= author {
                helped += 1;
            }
            let theirs = self.recognitions(helped);
            let common: Vec<LandmarkId> = mine
                .iter()
                .filter(|r| theirs.iter().any(|t| t.landmark == r.landmark))
                .map(|r| r.landmark)
                .collect();
            if !common.is_empty() {
                let tx = Transaction {
                    nonce,
                    body: TxBody::Assist(Assist {
                        helper: RobotId(author_id),
                        helped: RobotId(u32::try_from(helped).unwrap_or(u32::MAX)),
                        landmarks: common,
                        tick: self.tick,
                    }),
                };
                let signed = tx.sign(&self.keys[author], Some(&self.keys[helped]));
                return (author_id, nonce, signed);
            }
        }
        let tx = Transaction {
            nonce,
            body: TxBody::Observe(Observe {
                robot: RobotId(author_id),
                tick: self.tick,
                recognitions: mine,
            }),
        };
        (author_id, nonce, tx.sign(&self.keys[author], None))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navchain_core::Stake;
    use navchain_ledger::codec::Encode;
    use navchain_ledger::config::LedgerConfig;
    use navchain_ledger::genesis::{Genesis, GenesisRobot};

    // The world's transactions are valid on a fresh chain: signatures, nonces and ranges.
    #[test]
    fn world_transactions_apply() {
        let keys: Vec<Keypair> = (0..6u8).map(|i| Keypair::from_seed([i + 1; 32])).collect();
        let genesis = Genesis {
            robots: keys
                .iter()
                .map(|k| GenesisRobot {
                    key: k.public(),
                    stake: Stake::from_units(10),
                })
                .collect(),
            landmark_count: 40,
            distinctiveness_bps: Vec::new(),
        };
        let config = LedgerConfig::default();
        let state = navchain_ledger::state::State::genesis(&genesis, &config).unwrap();
        let mut world = World::new(7, keys, 40);
        let txs: Vec<SignedTx> = (0..60).map(|_| world.next_tx().2).collect();
        assert!(txs.iter().any(|t| matches!(t.tx.body, TxBody::Assist(_))));
        // Every signature holds, and every transaction applies in order.
        let verified: Vec<_> = state
            .keys()
            .verify_all(txs.clone())
            .into_iter()
            .map(Result::unwrap)
            .collect();
        let block = state.propose_block(0, RobotId(0), 1, verified);
        assert_eq!(
            block.txs.len(),
            txs.len(),
            "every world transaction must be valid"
        );
        let _ = Encode::to_bytes(block.get());
    }
}
