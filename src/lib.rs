//! quaver: the run-time player for precomputed interactive deformable dynamics
//! (James & Fatahalian, "Precomputing Interactive Dynamic Deformable Scenes", 2003).
//!
//! A portrait blob (`.qvp`, docs/FORMAT.md) is validated once by [`Portrait::open`];
//! any number of [`Player`]s then play it back in caller-owned memory. The crate is
//! `#![no_std]` without `alloc`, so the compiler proves that playback cannot allocate.
//! The C ABI (`include/quaver.h`) lives in [`ffi`].
#![no_std]
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]
// The run-time path never panics: no unwrap, expect or panic outside the tests.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

#[cfg(target_endian = "big")]
compile_error!("portraits are little-endian and read in place; big-endian targets are not supported");

// Builds that unwind (debug, tests) or sit inside std programs (the `std` feature) link
// std for its panic runtime only: `as _` binds no name, so no code here can use std or
// alloc in any configuration. The shipped release build (panic = "abort") links neither.
#[cfg(test)]
extern crate std;
#[cfg(all(not(test), any(feature = "std", panic = "unwind")))]
extern crate std as _;

/// cbindgen:ignore
mod bytes;
/// cbindgen:ignore
pub mod crc32c;
pub mod ffi;
/// cbindgen:ignore
pub mod format;
/// cbindgen:ignore
pub mod frames;
/// cbindgen:ignore
pub mod hit;
/// cbindgen:ignore
pub mod lookup;
/// cbindgen:ignore
pub mod morph;
/// cbindgen:ignore
pub mod player;
/// cbindgen:ignore
pub mod portrait;
/// cbindgen:ignore
pub mod reconstruct;
/// cbindgen:ignore
pub mod sections;
mod status;
/// cbindgen:ignore
pub mod surface;
#[cfg(test)]
mod test_rng;
/// cbindgen:ignore
pub mod transfer;

pub use format::Encoding;
pub use player::{Blend, Player, PlayerState};
pub use portrait::{Excitation, Irf, Meta, Portrait};
pub use reconstruct::reconstruct;
pub use status::{qv_status, QvResult, Status};

/// Library version: (major << 22) | (minor << 12) | patch.
/// cbindgen:ignore
pub const VERSION: u32 = (ffi::QV_VERSION_MAJOR << 22) | (ffi::QV_VERSION_MINOR << 12) | ffi::QV_VERSION_PATCH;

#[cfg(not(any(test, feature = "std", panic = "unwind")))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    // Unreachable by design (no unwrap, no unchecked indexing on any path); if it ever
    // happens, stop the process rather than unwind into C.
    extern "C" {
        fn abort() -> !;
    }
    // SAFETY: abort() from the C runtime every host links; it takes no arguments.
    unsafe { abort() }
}

// The precompiled `core` names `rust_eh_personality` in its unwind tables even though the
// shipped library is built with `panic = "abort"` and never unwinds (fat LTO would drop
// the reference, but Cargo does not apply LTO to a package that also builds an rlib).
// A *weak* definition satisfies the linker without clashing with the real one when an
// engine also links another Rust library that has std. It is never called.
#[cfg(all(
    not(any(test, feature = "std", panic = "unwind")),
    any(target_os = "linux", target_os = "android"),
    any(target_arch = "x86_64", target_arch = "aarch64", target_arch = "x86")
))]
core::arch::global_asm!(
    ".pushsection .text.rust_eh_personality,\"ax\",@progbits",
    ".weak rust_eh_personality",
    ".type rust_eh_personality,@function",
    "rust_eh_personality:",
    "ret",
    ".popsection",
);
#[cfg(all(not(any(test, feature = "std", panic = "unwind")), target_vendor = "apple"))]
core::arch::global_asm!(".globl _rust_eh_personality", ".weak_definition _rust_eh_personality", "_rust_eh_personality:", "ret");
