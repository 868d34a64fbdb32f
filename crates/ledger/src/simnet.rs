//! simnet: a deterministic simulated network hosting many consensus engines (to be written).
