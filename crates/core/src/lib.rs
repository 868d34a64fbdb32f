//! navchain-core
