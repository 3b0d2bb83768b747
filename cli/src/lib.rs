//! The `quaver` command's library half: what the binary and its tests share.

pub mod view;
