//! Proof-of-Navigation consensus engine (to be written).
