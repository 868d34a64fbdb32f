//! navchain-ledger: see DESIGN.md section 4.
