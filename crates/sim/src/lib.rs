//! navchain-sim: see DESIGN.md section 4.
