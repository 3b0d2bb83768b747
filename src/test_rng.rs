//! The unit tests' random bits.

/// xorshift32 (Marsaglia): the same sequence from the same nonzero seed, on every target.
pub(crate) fn xorshift(mut seed: u32) -> impl FnMut() -> u32 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed
    }
}
