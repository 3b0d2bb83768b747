//! quaver-bake: everything offline. It turns a scene into a portrait blob that the
//! run-time player (`quaver`) loads, and plays portraits back through that player to
//! measure them.

pub mod aligned;
pub mod asset;
pub mod bake;
pub mod demo;
pub mod error;
pub mod eval;
pub mod export;
pub mod hits;
pub mod inspect;
pub mod pack;
pub mod progress;
pub mod raster;
pub mod reduce;
pub mod results;
pub mod rng;
pub mod sample;
pub mod scene;
pub mod sim;
pub mod stability;
pub mod studies;
pub mod synthetic;
pub mod transfer;
pub mod transport;
pub mod tune;
