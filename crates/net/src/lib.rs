//! navchain-net: see DESIGN.md section 4.
