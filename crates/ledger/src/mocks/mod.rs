//! Byzantine behaviours that attack the consensus protocol (to be written).
