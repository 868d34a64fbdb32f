//! navchain-node: see DESIGN.md section 4.
