//! navchain-plan: see DESIGN.md section 4.
