//! fixed: data layer of the ledger (to be written).
