//! What several integration tests share.
pub mod textured;
