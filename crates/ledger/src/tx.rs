//! Transactions (DESIGN.md section 2): `Observe`, `Assist`, `NavOutcome`, `Evidence`, and
//! `Member` (join, leave, unbond: docs/PROTOCOL.md, "Membership").
//!
//! A [`Transaction`] is a per-author `nonce` and a [`TxBody`]. Its author is a field of the body
//! (the observing robot, the helper, the navigator, the reporter). The author signs the
//! canonical bytes of the transaction under [`Namespace::Tx`]; an `Assist` is also signed by the
//! helped robot under [`Namespace::Assist`], so one robot alone cannot inflate the alpha it is
//! given. A [`SignedTx`] holds the transaction and exactly as many signatures as it has signers,
//! in signer order. Its id is the blake3 hash of its canonical bytes (signatures included).
//!
//! Validation against the state (nonce, known robots, ranges, signatures) is in `state`; this
//! module only defines, encodes and signs. Robots are numbered by their position in the genesis
//! (`RobotId`), landmarks by their index in the world (`LandmarkId`).

use navchain_core::{Hash, LandmarkId, Recognition, RobotId, Stake};

use crate::codec::{Decode, Encode, Reader, put_list, put_option, put_u8, put_u64, put_version};
use crate::crypto::{Keypair, Namespace, PublicKey, Signature, sign, signed_message};
use crate::error::DecodeError;
use crate::votes::Equivocation;

/// Most recognitions one `Observe` may carry.
pub const RECOGNITIONS_MAX: u32 = 4096;
/// Most shared landmarks one `Assist` may name.
pub const ASSIST_LANDMARKS_MAX: u32 = 1024;
/// Most robots in one navigation chain (and most hop landmarks).
pub const CHAIN_LEN_MAX: u32 = 64;
/// Most recovered false claims one `NavOutcome` may list.
pub const FALSE_CLAIMS_MAX: u32 = 64;
/// The nonce every `Evidence` transaction carries. Evidence is not in its reporter's nonce
/// sequence (it neither needs nor advances the reporter's next nonce): it is valid once per
/// offence, `(offender, height, round)`, so a replay is refused as a duplicate. Sharing the
/// sequence made an engine's evidence race its own robot's transactions for a nonce, and the
/// loser never applied: a detected equivocation could go unslashed.
pub const EVIDENCE_NONCE: u64 = 0;

/// Robot `robot`'s current recognitions at logical tick `tick`, sorted by landmark, no repeats.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Observe {
    pub robot: RobotId,
    pub tick: u64,
    pub recognitions: Vec<Recognition>,
}

/// `helper` shared its view of the common `landmarks` with `helped` (a navigation hand-off).
/// Signed by both; counts toward `alpha(helped, helper)`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Assist {
    pub helper: RobotId,
    pub helped: RobotId,
    /// The common landmarks shared, sorted, no repeats, at least one.
    pub landmarks: Vec<LandmarkId>,
    pub tick: u64,
}

/// The landmark claim that turned out false: `claimant` said it sees `landmark`, and the
/// navigator homing to it found it absent or blocked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ContradictedClaim {
    pub claimant: RobotId,
    pub landmark: LandmarkId,
}

/// How a navigation ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NavResult {
    Reached,
    /// Failed at hop `hop` (0-based, `hop == chain.len()` is the final hop to the goal),
    /// naming the contradicted claim when there was one.
    Failed {
        hop: u32,
        contradicted: Option<ContradictedClaim>,
    },
}

/// Robot `robot` reached, or failed to reach, landmark `goal` along `chain` (the helpers in
/// order, not including `robot`), homing along `landmarks[h]` toward `chain[h]`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct NavOutcome {
    pub robot: RobotId,
    pub goal: LandmarkId,
    pub chain: Vec<RobotId>,
    pub landmarks: Vec<LandmarkId>,
    pub result: NavResult,
    pub tick: u64,
    /// The other false claims met along the route, those it recovered from (a robust route
    /// that tried a hop's next landmark after a claimed one was absent), for `Reached` and
    /// `Failed` alike: each claimant on the chain, no (claimant, landmark) twice, at most
    /// [`FALSE_CLAIMS_MAX`]. The claim that ended a failed route is its `contradicted`, not here.
    pub recovered: Vec<ContradictedClaim>,
}

impl NavOutcome {
    pub fn success(&self) -> bool {
        self.result == NavResult::Reached
    }

    /// Every false claim the outcome reports: the one that ended a failed route (if named),
    /// then the recovered ones, in order.
    pub fn false_claims(&self) -> impl Iterator<Item = ContradictedClaim> + '_ {
        let ended = match self.result {
            NavResult::Failed { contradicted, .. } => contradicted,
            NavResult::Reached => None,
        };
        ended.into_iter().chain(self.recovered.iter().copied())
    }
}

/// Proof of misbehaviour, reported by `reporter`. The proof type is the consensus layer's
/// (`messages::Equivocation`: two conflicting signed proposals or votes by one author for one
/// height and round); the offender is the proof's author.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Evidence {
    pub reporter: RobotId,
    pub equivocation: Equivocation,
}

/// A change of the team (docs/PROTOCOL.md, "Membership"), signed by `robot` alone.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Member {
    pub robot: RobotId,
    pub op: MemberOp,
}

/// What a [`Member`] transaction does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemberOp {
    /// `robot` sponsors a new identity with public key `key`, moving `bond` of its own stake to
    /// it (at least `join_bond_micro`). The new robot's id is the robot count before the
    /// transaction applied; it holds `bond` and votes from the next height on.
    Join { key: PublicKey, bond: Stake },
    /// `robot` leaves: its whole stake starts unbonding, so it holds no power from the next
    /// height on, and can still be slashed until it unbonds.
    Leave,
    /// `robot` takes its unbonding stake out of the ledger, once `unbond_delay_blocks` have
    /// passed since it left.
    Unbond,
}

impl MemberOp {
    pub fn name(&self) -> &'static str {
        match self {
            MemberOp::Join { .. } => "join",
            MemberOp::Leave => "leave",
            MemberOp::Unbond => "unbond",
        }
    }
}

/// The kind of a transaction, with its wire tag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum TxKind {
    Observe = 1,
    Assist = 2,
    NavOutcome = 3,
    Evidence = 4,
    Member = 5,
}

impl TxKind {
    pub fn name(self) -> &'static str {
        match self {
            TxKind::Observe => "Observe",
            TxKind::Assist => "Assist",
            TxKind::NavOutcome => "NavOutcome",
            TxKind::Evidence => "Evidence",
            TxKind::Member => "Member",
        }
    }
}

/// The content of a transaction.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TxBody {
    Observe(Observe),
    Assist(Assist),
    NavOutcome(NavOutcome),
    Evidence(Evidence),
    Member(Member),
}

/// A transaction: a per-author nonce and a body.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Transaction {
    pub nonce: u64,
    pub body: TxBody,
}

impl Transaction {
    pub fn kind(&self) -> TxKind {
        match &self.body {
            TxBody::Observe(_) => TxKind::Observe,
            TxBody::Assist(_) => TxKind::Assist,
            TxBody::NavOutcome(_) => TxKind::NavOutcome,
            TxBody::Evidence(_) => TxKind::Evidence,
            TxBody::Member(_) => TxKind::Member,
        }
    }

    /// The robot whose nonce this transaction uses and who signs it first.
    pub fn author(&self) -> RobotId {
        match &self.body {
            TxBody::Observe(o) => o.robot,
            TxBody::Assist(a) => a.helper,
            TxBody::NavOutcome(n) => n.robot,
            TxBody::Evidence(e) => e.reporter,
            TxBody::Member(m) => m.robot,
        }
    }

    /// Who must sign, in signature order, and under which namespace.
    pub fn signers(&self) -> Signers {
        match &self.body {
            TxBody::Assist(a) => {
                Signers::Two([(a.helper, Namespace::Tx), (a.helped, Namespace::Assist)])
            }
            _ => Signers::One([(self.author(), Namespace::Tx)]),
        }
    }

    /// Signs with the author's key and, for an `Assist`, the helped robot's key. A missing
    /// co-signer key leaves the transaction with only the author's signature, which validation
    /// refuses.
    pub fn sign(self, author: &Keypair, cosigner: Option<&Keypair>) -> SignedTx {
        let bytes = self.to_bytes();
        let mut signatures = vec![sign(author, Namespace::Tx, &bytes)];
        if let (Signers::Two(_), Some(cosigner)) = (self.signers(), cosigner) {
            signatures.push(sign(cosigner, Namespace::Assist, &bytes));
        }
        SignedTx {
            tx: self,
            signatures,
        }
    }
}

/// The signers of a transaction (one, or two for `Assist`), as a fixed array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signers {
    One([(RobotId, Namespace); 1]),
    Two([(RobotId, Namespace); 2]),
}

impl Signers {
    pub fn as_slice(&self) -> &[(RobotId, Namespace)] {
        match self {
            Signers::One(s) => s,
            Signers::Two(s) => s,
        }
    }
}

/// A transaction with its signatures, one per signer in [`Transaction::signers`] order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SignedTx {
    pub tx: Transaction,
    pub signatures: Vec<Signature>,
}

impl SignedTx {
    /// blake3 of the canonical bytes (transaction and signatures).
    pub fn id(&self) -> Hash {
        Hash::of(&self.to_bytes())
    }

    /// For each signer: (robot, namespace, the exact signed bytes `tag || tx bytes`, signature).
    /// A signature missing from a malformed transaction is left out; validation counts them.
    pub fn signed_messages(&self) -> Vec<(RobotId, Namespace, Vec<u8>, Signature)> {
        let bytes = self.tx.to_bytes();
        self.tx
            .signers()
            .as_slice()
            .iter()
            .zip(&self.signatures)
            .map(|((robot, ns), sig)| (*robot, *ns, signed_message(*ns, &bytes), *sig))
            .collect()
    }
}

// ---------------------------------------------------------------- encoding

impl Encode for ContradictedClaim {
    fn encode(&self, out: &mut Vec<u8>) {
        self.claimant.encode(out);
        self.landmark.encode(out);
    }
}

impl Decode for ContradictedClaim {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(ContradictedClaim {
            claimant: RobotId(r.u32("claimant")?),
            landmark: LandmarkId(r.u32("claimed landmark")?),
        })
    }
}

fn encode_body(body: &TxBody, out: &mut Vec<u8>) {
    match body {
        TxBody::Observe(o) => {
            o.robot.encode(out);
            put_u64(out, o.tick);
            put_list(out, &o.recognitions);
        }
        TxBody::Assist(a) => {
            a.helper.encode(out);
            a.helped.encode(out);
            put_list(out, &a.landmarks);
            put_u64(out, a.tick);
        }
        TxBody::NavOutcome(n) => {
            n.robot.encode(out);
            n.goal.encode(out);
            put_list(out, &n.chain);
            put_list(out, &n.landmarks);
            match n.result {
                NavResult::Reached => put_u8(out, 0),
                NavResult::Failed { hop, contradicted } => {
                    put_u8(out, 1);
                    crate::codec::put_u32(out, hop);
                    put_option(out, &contradicted);
                }
            }
            put_u64(out, n.tick);
            put_list(out, &n.recovered);
        }
        TxBody::Evidence(e) => {
            e.reporter.encode(out);
            e.equivocation.encode(out);
        }
        TxBody::Member(m) => {
            m.robot.encode(out);
            match m.op {
                MemberOp::Join { key, bond } => {
                    put_u8(out, 0);
                    key.encode(out);
                    bond.encode(out);
                }
                MemberOp::Leave => put_u8(out, 1),
                MemberOp::Unbond => put_u8(out, 2),
            }
        }
    }
}

fn decode_body(tag: u8, r: &mut Reader<'_>) -> Result<TxBody, DecodeError> {
    Ok(match tag {
        1 => TxBody::Observe(Observe {
            robot: RobotId(r.u32("observe robot")?),
            tick: r.u64("observe tick")?,
            recognitions: r.list(RECOGNITIONS_MAX, "recognitions")?,
        }),
        2 => TxBody::Assist(Assist {
            helper: RobotId(r.u32("assist helper")?),
            helped: RobotId(r.u32("assist helped")?),
            landmarks: r.list(ASSIST_LANDMARKS_MAX, "assist landmarks")?,
            tick: r.u64("assist tick")?,
        }),
        3 => {
            let robot = RobotId(r.u32("navoutcome robot")?);
            let goal = LandmarkId(r.u32("navoutcome goal")?);
            let chain = r.list(CHAIN_LEN_MAX, "navoutcome chain")?;
            let landmarks = r.list(CHAIN_LEN_MAX, "navoutcome landmarks")?;
            let result = match r.u8("navoutcome result")? {
                0 => NavResult::Reached,
                1 => NavResult::Failed {
                    hop: r.u32("failed hop")?,
                    contradicted: r.option("contradicted claim")?,
                },
                tag => {
                    return Err(DecodeError::BadTag {
                        what: "navoutcome result",
                        tag,
                    });
                }
            };
            let tick = r.u64("navoutcome tick")?;
            let recovered = r.list(FALSE_CLAIMS_MAX, "navoutcome recovered claims")?;
            TxBody::NavOutcome(NavOutcome {
                robot,
                goal,
                chain,
                landmarks,
                result,
                tick,
                recovered,
            })
        }
        4 => TxBody::Evidence(Evidence {
            reporter: RobotId(r.u32("evidence reporter")?),
            equivocation: Equivocation::decode(r)?,
        }),
        5 => TxBody::Member(Member {
            robot: RobotId(r.u32("member robot")?),
            op: match r.u8("member op")? {
                0 => MemberOp::Join {
                    key: PublicKey::decode(r)?,
                    bond: Stake::decode(r)?,
                },
                1 => MemberOp::Leave,
                2 => MemberOp::Unbond,
                tag => {
                    return Err(DecodeError::BadTag {
                        what: "member op",
                        tag,
                    });
                }
            },
        }),
        tag => {
            return Err(DecodeError::BadTag {
                what: "transaction kind",
                tag,
            });
        }
    })
}

impl Encode for Transaction {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u8(out, self.kind() as u8);
        put_u64(out, self.nonce);
        encode_body(&self.body, out);
    }
}

impl Decode for Transaction {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("transaction")?;
        let tag = r.u8("transaction kind")?;
        let nonce = r.u64("nonce")?;
        let body = decode_body(tag, r)?;
        Ok(Transaction { nonce, body })
    }
}

impl Encode for SignedTx {
    fn encode(&self, out: &mut Vec<u8>) {
        self.tx.encode(out);
        // The signature count is implied by the kind; a malformed in-memory value with the
        // wrong count still encodes (and fails validation), keeping `encode` total.
        for sig in &self.signatures {
            sig.encode(out);
        }
    }
}

impl Decode for SignedTx {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let tx = Transaction::decode(r)?;
        let count = tx.signers().as_slice().len();
        let mut signatures = Vec::with_capacity(count);
        for _ in 0..count {
            signatures.push(Signature::decode(r)?);
        }
        Ok(SignedTx { tx, signatures })
    }
}
