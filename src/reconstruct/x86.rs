//! The kernels for x86-64: SSE2 always, AVX and F16C when the CPU has them.

use core::arch::x86_64::*;

use super::*;

pub(super) fn blocked_sse2(job: &Job<'_, '_>, out: &mut [f32]) -> QvResult<()> {
    type Rest = [f32; 3 * BLOCK];
    // SAFETY: the loop hands each kernel exactly r × 3 × 8 elements of u; SSE2 is in
    // the x86-64 baseline.
    let part32 = |u: &[f32], q: &[f32], start: &Lanes| unsafe { sse2_lanes(sse2_sums_f32(u.as_ptr(), q, sse2_from_lanes(start))) };
    // SAFETY: as above.
    let part16 = |u: &[u16], q: &[f32], start: &Lanes| unsafe { sse2_lanes(sse2_sums_f16(u.as_ptr(), q, sse2_from_lanes(start))) };
    // SAFETY: as above.
    let whole32 = |u: &[f32], q: &[f32], rest: &Rest, out: &mut Rest| unsafe { sse2_store_points(sse2_sums_f32(u.as_ptr(), q, sse2_load_points(rest)), out) };
    // SAFETY: as above.
    let whole16 = |u: &[u16], q: &[f32], rest: &Rest, out: &mut Rest| unsafe { sse2_store_points(sse2_sums_f16(u.as_ptr(), q, sse2_load_points(rest)), out) };
    // Six chains of adds already (three axes, two halves): a pair runs one by one.
    let pair32 = |u: &[f32], q: &[f32], rest: [&Rest; 2], out: [&mut Rest; 2]| one_then_other(whole32, u, q, rest, out);
    let pair16 = |u: &[u16], q: &[f32], rest: [&Rest; 2], out: [&mut Rest; 2]| one_then_other(whole16, u, q, rest, out);
    block_loop!(job, out, part32, part16, whole32, whole16, pair32, pair16)
}

/// # Safety
/// The CPU supports AVX and F16C.
#[target_feature(enable = "avx,f16c")]
pub(super) unsafe fn blocked_avx(job: &Job<'_, '_>, out: &mut [f32]) -> QvResult<()> {
    type Rest = [f32; 3 * BLOCK];
    // SAFETY: r × 3 × 8 elements of u, and AVX with F16C per this function's contract.
    let part32 = |u: &[f32], q: &[f32], start: &Lanes| unsafe { avx_lanes(avx_sums_f32(u.as_ptr(), q, avx_from_lanes(start))) };
    // SAFETY: as above.
    let part16 = |u: &[u16], q: &[f32], start: &Lanes| unsafe { avx_lanes(avx_sums_f16(u.as_ptr(), q, avx_from_lanes(start))) };
    // SAFETY: as above.
    let whole32 = |u: &[f32], q: &[f32], rest: &Rest, out: &mut Rest| unsafe { avx_store_points(avx_sums_f32(u.as_ptr(), q, avx_load_points(rest)), out) };
    // SAFETY: as above.
    let whole16 = |u: &[u16], q: &[f32], rest: &Rest, out: &mut Rest| unsafe { avx_store_points(avx_sums_f16(u.as_ptr(), q, avx_load_points(rest)), out) };
    // SAFETY: 2 × r × 3 × 8 elements of u; AVX with F16C as above.
    let pair32 = |u: &[f32], q: &[f32], [r0, r1]: [&Rest; 2], [o0, o1]: [&mut Rest; 2]| unsafe {
        let (a, b) = avx_pair_f32(u.as_ptr(), u.len() / 2, q, avx_load_points(r0), avx_load_points(r1));
        avx_store_points(a, o0);
        avx_store_points(b, o1);
    };
    // SAFETY: as above.
    let pair16 = |u: &[u16], q: &[f32], [r0, r1]: [&Rest; 2], [o0, o1]: [&mut Rest; 2]| unsafe {
        if q.len() > PAIRED_F16_MODES {
            return one_then_other(whole16, u, q, [r0, r1], [o0, o1]);
        }
        let (a, b) = avx_pair_f16(u.as_ptr(), u.len() / 2, q, avx_load_points(r0), avx_load_points(r1));
        avx_store_points(a, o0);
        avx_store_points(b, o1);
    };
    block_loop!(job, out, part32, part16, whole32, whole16, pair32, pair16)
}

/// Up to this many modes, two f16 blocks go through the AVX kernel together.
const PAIRED_F16_MODES: usize = 16;

/// Eight lanes per axis as two SSE vectors.
type Sse = [[__m128; 2]; 3];

#[inline(always)]
fn sse2_from_lanes(start: &Lanes) -> Sse {
    // SAFETY: SSE2 is in the x86-64 baseline; each load reads 4 of a lane row's 8.
    core::array::from_fn(|axis| core::array::from_fn(|half| unsafe { _mm_loadu_ps(start[axis].as_ptr().add(4 * half)) }))
}

#[inline(always)]
fn sse2_lanes(acc: Sse) -> Lanes {
    let mut lanes = [[0.0f32; BLOCK]; 3];
    for (row, sums) in lanes.iter_mut().zip(acc) {
        for (half, v) in sums.into_iter().enumerate() {
            // SAFETY: 4 floats into a row of 8.
            unsafe { _mm_storeu_ps(row.as_mut_ptr().add(4 * half), v) };
        }
    }
    lanes
}

/// Four xyz points (12 floats) to their x, y and z vectors: three loads and five
/// shuffles.
///
/// # Safety
/// `p` points at 12 readable floats.
#[inline(always)]
unsafe fn sse2_points_to_axes(p: *const f32) -> [__m128; 3] {
    // SAFETY: the caller guarantees the reads.
    unsafe {
        let (m0, m1, m2) = (_mm_loadu_ps(p), _mm_loadu_ps(p.add(4)), _mm_loadu_ps(p.add(8)));
        // m0 = x0 y0 z0 x1, m1 = y1 z1 x2 y2, m2 = z2 x3 y3 z3
        let xy = _mm_shuffle_ps::<0b10_01_11_10>(m1, m2); // x2 y2 x3 y3
        let yz = _mm_shuffle_ps::<0b01_00_10_01>(m0, m1); // y0 z0 y1 z1
        [_mm_shuffle_ps::<0b10_00_11_00>(m0, xy), _mm_shuffle_ps::<0b11_01_10_00>(yz, xy), _mm_shuffle_ps::<0b11_00_11_01>(yz, m2)]
    }
}

/// The inverse of `sse2_points_to_axes`: six shuffles and three stores.
///
/// # Safety
/// `p` points at 12 writable floats.
#[inline(always)]
unsafe fn sse2_axes_to_points([x, y, z]: [__m128; 3], p: *mut f32) {
    // SAFETY: the caller guarantees the writes.
    unsafe {
        let xy = _mm_shuffle_ps::<0b10_00_10_00>(x, y); // x0 x2 y0 y2
        let yz = _mm_shuffle_ps::<0b11_01_11_01>(y, z); // y1 y3 z1 z3
        let zx = _mm_shuffle_ps::<0b11_01_10_00>(z, x); // z0 z2 x1 x3
        _mm_storeu_ps(p, _mm_shuffle_ps::<0b10_00_10_00>(xy, zx));
        _mm_storeu_ps(p.add(4), _mm_shuffle_ps::<0b11_01_10_00>(yz, xy));
        _mm_storeu_ps(p.add(8), _mm_shuffle_ps::<0b11_01_11_01>(zx, yz));
    }
}

#[inline(always)]
fn sse2_load_points(rest: &[f32; 3 * BLOCK]) -> Sse {
    // SAFETY: 12 floats at 0 and at 12 of 24.
    let [lo, hi] = [0, 12].map(|at| unsafe { sse2_points_to_axes(rest.as_ptr().add(at)) });
    core::array::from_fn(|axis| [lo[axis], hi[axis]])
}

#[inline(always)]
fn sse2_store_points(acc: Sse, out: &mut [f32; 3 * BLOCK]) {
    // SAFETY: 12 floats at 0 and at 12 of 24.
    unsafe {
        sse2_axes_to_points(acc.map(|a| a[0]), out.as_mut_ptr());
        sse2_axes_to_points(acc.map(|a| a[1]), out.as_mut_ptr().add(12));
    }
}

/// acc + Σᵢ uᵢ qᵢ, mode by mode, lane by lane.
///
/// # Safety
/// `block` points at q.len() × 3 × 8 readable floats.
#[inline(always)]
unsafe fn sse2_sums_f32(block: *const f32, q: &[f32], mut acc: Sse) -> Sse {
    // SAFETY: the caller guarantees the reads; loads are unaligned.
    unsafe {
        for (i, &qi) in q.iter().enumerate() {
            let qv = _mm_set1_ps(qi);
            let mode = block.add(i * 3 * BLOCK);
            for axis in 0..3 {
                for half in 0..2 {
                    let u = _mm_loadu_ps(mode.add(axis * BLOCK + 4 * half));
                    acc[axis][half] = _mm_add_ps(acc[axis][half], _mm_mul_ps(u, qv));
                }
            }
        }
        acc
    }
}

/// Four halves to floats, exactly (finite inputs): magnitude bits into an f32,
/// times 2¹¹², sign back.
#[inline(always)]
unsafe fn sse2_half4(h: __m128i) -> __m128 {
    // SAFETY: SSE2 is in the x86-64 baseline; register-only operations.
    unsafe {
        let wide = _mm_unpacklo_epi16(h, _mm_setzero_si128());
        let magnitude = _mm_slli_epi32(_mm_and_si128(wide, _mm_set1_epi32(0x7FFF)), 13);
        let sign = _mm_slli_epi32(_mm_and_si128(wide, _mm_set1_epi32(0x8000)), 16);
        let scaled = _mm_mul_ps(_mm_castsi128_ps(magnitude), _mm_set1_ps(5.192_297e33));
        _mm_or_ps(scaled, _mm_castsi128_ps(sign))
    }
}

/// As `sse2_sums_f32` over halves.
///
/// # Safety
/// `block` points at q.len() × 3 × 8 readable halves.
#[inline(always)]
unsafe fn sse2_sums_f16(block: *const u16, q: &[f32], mut acc: Sse) -> Sse {
    // SAFETY: the caller guarantees the reads (8 halves = one unaligned 128-bit
    // load per axis).
    unsafe {
        for (i, &qi) in q.iter().enumerate() {
            let qv = _mm_set1_ps(qi);
            let mode = block.add(i * 3 * BLOCK);
            for axis in 0..3 {
                let raw = _mm_loadu_si128(mode.add(axis * BLOCK).cast());
                let lo = sse2_half4(raw);
                let hi = sse2_half4(_mm_srli_si128(raw, 8));
                acc[axis][0] = _mm_add_ps(acc[axis][0], _mm_mul_ps(lo, qv));
                acc[axis][1] = _mm_add_ps(acc[axis][1], _mm_mul_ps(hi, qv));
            }
        }
        acc
    }
}

/// # Safety
/// The CPU supports AVX.
#[inline]
#[target_feature(enable = "avx,f16c")]
unsafe fn avx_from_lanes(start: &Lanes) -> [__m256; 3] {
    // SAFETY: 8 floats from each row of 8; AVX per the contract.
    start.map(|row| unsafe { _mm256_loadu_ps(row.as_ptr()) })
}

/// # Safety
/// The CPU supports AVX.
#[inline]
#[target_feature(enable = "avx,f16c")]
unsafe fn avx_lanes(acc: [__m256; 3]) -> Lanes {
    let mut lanes = [[0.0f32; BLOCK]; 3];
    for (row, v) in lanes.iter_mut().zip(acc) {
        // SAFETY: 8 floats into a row of 8; AVX per the contract.
        unsafe { _mm256_storeu_ps(row.as_mut_ptr(), v) };
    }
    lanes
}

/// Eight xyz points to their x, y and z vectors: six loads and five shuffles
/// (`sse2_points_to_axes` in each 128-bit half).
///
/// # Safety
/// The CPU supports AVX.
#[inline]
#[target_feature(enable = "avx,f16c")]
unsafe fn avx_load_points(rest: &[f32; 3 * BLOCK]) -> [__m256; 3] {
    // SAFETY: six loads of 4 inside 24 floats; AVX per the contract.
    unsafe {
        let p = rest.as_ptr();
        let pair = |at: usize| _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(_mm_loadu_ps(p.add(at))), _mm_loadu_ps(p.add(at + 12)));
        let (m0, m1, m2) = (pair(0), pair(4), pair(8));
        let xy = _mm256_shuffle_ps::<0b10_01_11_10>(m1, m2);
        let yz = _mm256_shuffle_ps::<0b01_00_10_01>(m0, m1);
        [_mm256_shuffle_ps::<0b10_00_11_00>(m0, xy), _mm256_shuffle_ps::<0b11_01_10_00>(yz, xy), _mm256_shuffle_ps::<0b11_00_11_01>(yz, m2)]
    }
}

/// The inverse of `avx_load_points`.
///
/// # Safety
/// The CPU supports AVX.
#[inline]
#[target_feature(enable = "avx,f16c")]
unsafe fn avx_store_points([x, y, z]: [__m256; 3], out: &mut [f32; 3 * BLOCK]) {
    // SAFETY: six stores of 4 inside 24 floats; AVX per the contract.
    unsafe {
        let xy = _mm256_shuffle_ps::<0b10_00_10_00>(x, y);
        let yz = _mm256_shuffle_ps::<0b11_01_11_01>(y, z);
        let zx = _mm256_shuffle_ps::<0b11_01_10_00>(z, x);
        let m0 = _mm256_shuffle_ps::<0b10_00_10_00>(xy, zx);
        let m1 = _mm256_shuffle_ps::<0b11_01_10_00>(yz, xy);
        let m2 = _mm256_shuffle_ps::<0b11_01_11_01>(zx, yz);
        let p = out.as_mut_ptr();
        for (at, m) in [(0, m0), (4, m1), (8, m2)] {
            _mm_storeu_ps(p.add(at), _mm256_castps256_ps128(m));
            _mm_storeu_ps(p.add(at + 12), _mm256_extractf128_ps::<1>(m));
        }
    }
}

/// acc + Σᵢ uᵢ qᵢ, mode by mode, 8 lanes per axis.
///
/// # Safety
/// As `sse2_sums_f32`, and the CPU supports AVX.
#[inline]
#[target_feature(enable = "avx,f16c")]
unsafe fn avx_sums_f32(block: *const f32, q: &[f32], mut acc: [__m256; 3]) -> [__m256; 3] {
    // SAFETY: the caller guarantees the reads and AVX.
    unsafe {
        for (i, &qi) in q.iter().enumerate() {
            let qv = _mm256_set1_ps(qi);
            let mode = block.add(i * 3 * BLOCK);
            for (axis, a) in acc.iter_mut().enumerate() {
                *a = _mm256_add_ps(*a, _mm256_mul_ps(_mm256_loadu_ps(mode.add(axis * BLOCK)), qv));
            }
        }
        acc
    }
}

/// As `avx_sums_f32` over halves.
///
/// # Safety
/// As `sse2_sums_f16`, and the CPU supports AVX and F16C (exact half conversion).
#[inline]
#[target_feature(enable = "avx,f16c")]
unsafe fn avx_sums_f16(block: *const u16, q: &[f32], mut acc: [__m256; 3]) -> [__m256; 3] {
    // SAFETY: the caller guarantees the reads, AVX and F16C.
    unsafe {
        for (i, &qi) in q.iter().enumerate() {
            let qv = _mm256_set1_ps(qi);
            let mode = block.add(i * 3 * BLOCK);
            for (axis, a) in acc.iter_mut().enumerate() {
                let u = _mm256_cvtph_ps(_mm_loadu_si128(mode.add(axis * BLOCK).cast()));
                *a = _mm256_add_ps(*a, _mm256_mul_ps(u, qv));
            }
        }
        acc
    }
}

/// `avx_sums_f32` on two blocks at once (the second `next` floats after the first):
/// six independent chains of adds instead of three, each lane's in mode order.
///
/// # Safety
/// `block` points at 2 × q.len() × 3 × 8 readable floats, `next` = q.len() × 3 × 8,
/// and the CPU supports AVX.
#[inline]
#[target_feature(enable = "avx,f16c")]
unsafe fn avx_pair_f32(block: *const f32, next: usize, q: &[f32], mut a: [__m256; 3], mut b: [__m256; 3]) -> ([__m256; 3], [__m256; 3]) {
    // SAFETY: the caller guarantees the reads and AVX.
    unsafe {
        for (i, &qi) in q.iter().enumerate() {
            let qv = _mm256_set1_ps(qi);
            let mode = block.add(i * 3 * BLOCK);
            for axis in 0..3 {
                a[axis] = _mm256_add_ps(a[axis], _mm256_mul_ps(_mm256_loadu_ps(mode.add(axis * BLOCK)), qv));
                b[axis] = _mm256_add_ps(b[axis], _mm256_mul_ps(_mm256_loadu_ps(mode.add(next + axis * BLOCK)), qv));
            }
        }
        (a, b)
    }
}

/// As `avx_pair_f32` over halves.
///
/// # Safety
/// As `avx_pair_f32` in halves, and the CPU supports F16C.
#[inline]
#[target_feature(enable = "avx,f16c")]
unsafe fn avx_pair_f16(block: *const u16, next: usize, q: &[f32], mut a: [__m256; 3], mut b: [__m256; 3]) -> ([__m256; 3], [__m256; 3]) {
    // SAFETY: the caller guarantees the reads, AVX and F16C.
    unsafe {
        for (i, &qi) in q.iter().enumerate() {
            let qv = _mm256_set1_ps(qi);
            let mode = block.add(i * 3 * BLOCK);
            for axis in 0..3 {
                let u = _mm256_cvtph_ps(_mm_loadu_si128(mode.add(axis * BLOCK).cast()));
                let v = _mm256_cvtph_ps(_mm_loadu_si128(mode.add(next + axis * BLOCK).cast()));
                a[axis] = _mm256_add_ps(a[axis], _mm256_mul_ps(u, qv));
                b[axis] = _mm256_add_ps(b[axis], _mm256_mul_ps(v, qv));
            }
        }
        (a, b)
    }
}
