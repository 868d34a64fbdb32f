//! navchain-store: see DESIGN.md section 4.
