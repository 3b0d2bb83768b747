//! Positions from reduced states: p = p_rest + U q over any vertex range (so several
//! threads can fill one mesh), for one state or for many instances of one portrait in
//! one pass over U.
//!
//! A blocked basis (`BBLK`) is read 8 vertices at a time: per mode one vector per axis,
//! times q_i broadcast, into eight x, eight y and eight z sums; the same loop compiles to
//! SSE2 or NEON lanes, and on x86-64 CPUs with AVX to 8-wide vectors (detected at run
//! time, without std). Every lane adds the same products in the same order as the
//! scalar loop over a vertex-major basis (no fused multiply-add), so every path gives
//! the same bits.

use crate::sections::basis::{Basis, Blocks, BLOCK};
use crate::sections::Portrait;
use crate::status::{QvResult, Status};

/// Positions p = p_rest + U q for a vertex range, from any reduced state `q`.
/// `xyz` must hold at least `3 * count` floats; it is written only on success.
pub fn reconstruct(portrait: &Portrait<'_>, q: &[f32], first: u32, count: u32, xyz: &mut [f32]) -> QvResult<()> {
    reconstruct_many(portrait, &[q], first, count, xyz, 3 * count as usize)
}

/// Positions of `count` vertices from `first` for each state of `states` (one per
/// instance), instance k's at `xyz[k * stride ..]` (stride ≥ 3 × count), reading U once
/// for all of them. Bit for bit what `reconstruct` gives each state alone. `xyz` is
/// written only on success.
pub fn reconstruct_many(portrait: &Portrait<'_>, states: &[&[f32]], first: u32, count: u32, xyz: &mut [f32], stride: usize) -> QvResult<()> {
    let r = portrait.reduced_dim();
    let end = first.checked_add(count).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
    if end > portrait.meta().vertex_count || states.iter().any(|q| q.len() < r) {
        return Err(Status::QV_ERROR_OUT_OF_RANGE);
    }
    let n = count as usize;
    if stride < 3 * n {
        return Err(Status::QV_ERROR_OUT_OF_RANGE);
    }
    let need = match states.len() {
        0 => 0,
        k => (k - 1).checked_mul(stride).and_then(|a| a.checked_add(3 * n)).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?,
    };
    let out = xyz.get_mut(..need).ok_or(Status::QV_ERROR_BUFFER_TOO_SMALL)?;
    let rest = portrait.rest_positions().get(3 * first as usize..3 * end as usize).ok_or(Status::QV_ERROR_MALFORMED)?;
    match portrait.basis() {
        Basis::Vertex(_) => {
            let rows = portrait.basis_rows(first as usize, n).ok_or(Status::QV_ERROR_MALFORMED)?;
            for (k, q) in states.iter().enumerate() {
                let dst = out.get_mut(k * stride..k * stride + 3 * n).ok_or(Status::QV_ERROR_MALFORMED)?;
                vertex_major(rows, rest, q.get(..r).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?, dst);
            }
            Ok(())
        }
        Basis::Blocked(blocks) => blocked(blocks, r, rest, states, first as usize, n, out, stride),
    }
}

/// The scalar loop over [vertex][mode][xyz] rows: x = p₀ + Σᵢ uᵢ qᵢ, mode by mode.
fn vertex_major(rows: &[f32], rest: &[f32], q: &[f32], out: &mut [f32]) {
    let r = q.len();
    for ((p, p0), row) in out.chunks_exact_mut(3).zip(rest.chunks_exact(3)).zip(rows.chunks_exact(3 * r)) {
        let (mut x, mut y, mut z) = (p0[0], p0[1], p0[2]);
        for (u, &qi) in row.chunks_exact(3).zip(q) {
            x += u[0] * qi;
            y += u[1] * qi;
            z += u[2] * qi;
        }
        p[0] = x;
        p[1] = y;
        p[2] = z;
    }
}

/// Lanes of one block: eight vertices' x, y and z.
type Lanes = [[f32; BLOCK]; 3];

/// Every block that overlaps [first, first + n), each state in turn over a chunk of
/// blocks while their basis is in cache. The loop is compiled three times around its
/// block kernel: portable, SSE2 (the x86-64 baseline) and AVX with F16C (chosen at run
/// time); every kernel adds the products lane by lane in mode order without fusing, so
/// all give the same bits.
#[allow(clippy::too_many_arguments)]
fn blocked(blocks: Blocks<'_>, r: usize, rest: &[f32], states: &[&[f32]], first: usize, n: usize, out: &mut [f32], stride: usize) -> QvResult<()> {
    if n < BLOCK / 4 {
        return lanes_alone(blocks, r, rest, states, first, n, out, stride);
    }
    let job = Job { blocks, r, rest, states, first, n, stride };
    #[cfg(target_arch = "x86_64")]
    {
        if cpu::has_avx_f16c() {
            // SAFETY: the CPU and the OS support AVX and F16C (checked just above).
            return unsafe { x86::blocked_avx(&job, out) };
        }
        x86::blocked_sse2(&job, out)
    }
    #[cfg(not(target_arch = "x86_64"))]
    portable::blocked(&job, out)
}

/// A vertex or two (a triangle's corner, say) without the rest of its block: each lane's
/// sum alone, in the kernels' order, so the same bits.
#[allow(clippy::too_many_arguments)]
fn lanes_alone(blocks: Blocks<'_>, r: usize, rest: &[f32], states: &[&[f32]], first: usize, n: usize, out: &mut [f32], stride: usize) -> QvResult<()> {
    let block_len = r * 3 * BLOCK;
    for (k, q) in states.iter().enumerate() {
        let q = q.get(..r).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
        for vertex in first..first + n {
            let (b, lane, at) = (vertex / BLOCK, vertex % BLOCK, 3 * (vertex - first));
            let start = rest.get(at..at + 3).ok_or(Status::QV_ERROR_MALFORMED)?;
            let dst = out.get_mut(k * stride + at..k * stride + at + 3).ok_or(Status::QV_ERROR_MALFORMED)?;
            let range = b * block_len..(b + 1) * block_len;
            match blocks {
                Blocks::F32(v) => lane_alone(v.get(range).ok_or(Status::QV_ERROR_MALFORMED)?, q, lane, start, dst, |u| u),
                Blocks::F16(v) => lane_alone(v.get(range).ok_or(Status::QV_ERROR_MALFORMED)?, q, lane, start, dst, decode_f16),
            }
        }
    }
    Ok(())
}

/// One lane of one block: x = p₀ + Σᵢ uᵢ qᵢ per axis, mode by mode.
#[inline(always)]
fn lane_alone<T: Copy>(block: &[T], q: &[f32], lane: usize, start: &[f32], dst: &mut [f32], decode: impl Fn(T) -> f32) {
    let mut sum = [0.0f32; 3];
    sum.copy_from_slice(start);
    for (mode, &qi) in block.chunks_exact(3 * BLOCK).zip(q) {
        for (axis, s) in sum.iter_mut().enumerate() {
            if let Some(&u) = mode.get(axis * BLOCK + lane) {
                *s += decode(u) * qi;
            }
        }
    }
    dst.copy_from_slice(&sum);
}

/// One call's work.
struct Job<'a, 'b> {
    blocks: Blocks<'a>,
    r: usize,
    rest: &'b [f32],
    states: &'b [&'b [f32]],
    first: usize,
    n: usize,
    stride: usize,
}

/// The block loop around three kernels per basis encoding: `$f32` and `$f16` take
/// (u, q, start lanes) and return lanes, for blocks the range covers in part; `$full32`
/// and `$full16` take (u, q, the block's 8 rest points, its 8 output points) as xyz
/// triples, for whole blocks, so a vector kernel can transpose them in registers;
/// `$pair32` and `$pair16` take two whole blocks side by side (u of both, q, their rest
/// and output points), so a kernel can run both blocks' sums at once and hide the
/// latency of each lane's chain of adds without changing its order.
macro_rules! block_loop {
    ($job:expr, $out:expr, $f32:expr, $f16:expr, $full32:expr, $full16:expr, $pair32:expr, $pair16:expr) => {{
        let job: &Job<'_, '_> = $job;
        let out: &mut [f32] = $out;
        let r = job.r;
        let block_len = r * 3 * BLOCK;
        let (first, n) = (job.first, job.n);
        let (first_block, end_block) = (first / BLOCK, (first + n).div_ceil(BLOCK));
        // Blocks whose basis fits in L1 together (an even number, at least a pair), each
        // state over all of them before the next: every state's output is written in runs
        // of a chunk's vertices, which the hardware prefetchers follow, where one block at
        // a time across many states scatters short writes over as many streams.
        let chunk = (CHUNK_BYTES / (4 * block_len)).max(2) & !1;
        let mut c = first_block;
        while c < end_block {
            let c_end = (c + chunk).min(end_block);
            for (k, q) in job.states.iter().enumerate() {
                let q = q.get(..r).ok_or(Status::QV_ERROR_OUT_OF_RANGE)?;
                let mut b = c;
                while b < c_end {
                    // The lanes of this block inside the range, and where they go.
                    let lane_lo = first.max(b * BLOCK) - b * BLOCK;
                    let lane_hi = (first + n).min((b + 1) * BLOCK) - b * BLOCK;
                    let base = 3 * (b * BLOCK + lane_lo - first);
                    let at = k * job.stride + base;
                    if lane_lo == 0 && b + 2 <= c_end && (b + 2) * BLOCK <= first + n {
                        let (r0, r1) = halves(job.rest.get(base..base + 6 * BLOCK).ok_or(Status::QV_ERROR_MALFORMED)?)?;
                        let range = b * block_len..(b + 2) * block_len;
                        let (o0, o1) = halves_mut(out.get_mut(at..at + 6 * BLOCK).ok_or(Status::QV_ERROR_MALFORMED)?)?;
                        match job.blocks {
                            Blocks::F32(v) => $pair32(v.get(range).ok_or(Status::QV_ERROR_MALFORMED)?, q, [r0, r1], [o0, o1]),
                            Blocks::F16(v) => $pair16(v.get(range).ok_or(Status::QV_ERROR_MALFORMED)?, q, [r0, r1], [o0, o1]),
                        }
                        b += 2;
                        continue;
                    }
                    let here = job.rest.get(base..base + 3 * (lane_hi - lane_lo)).ok_or(Status::QV_ERROR_MALFORMED)?;
                    let range = b * block_len..(b + 1) * block_len;
                    b += 1;
                    if let Ok(whole) = <&[f32; 3 * BLOCK]>::try_from(here) {
                        let dst = out.get_mut(at..at + 3 * BLOCK).ok_or(Status::QV_ERROR_MALFORMED)?;
                        let dst = <&mut [f32; 3 * BLOCK]>::try_from(dst).map_err(|_| Status::QV_ERROR_MALFORMED)?;
                        match job.blocks {
                            Blocks::F32(v) => $full32(v.get(range).ok_or(Status::QV_ERROR_MALFORMED)?, q, whole, dst),
                            Blocks::F16(v) => $full16(v.get(range).ok_or(Status::QV_ERROR_MALFORMED)?, q, whole, dst),
                        }
                        continue;
                    }
                    let start = gather(here, lane_lo);
                    let lanes = match job.blocks {
                        Blocks::F32(v) => $f32(v.get(range).ok_or(Status::QV_ERROR_MALFORMED)?, q, &start),
                        Blocks::F16(v) => $f16(v.get(range).ok_or(Status::QV_ERROR_MALFORMED)?, q, &start),
                    };
                    scatter(&lanes, lane_lo, out.get_mut(at..at + 3 * (lane_hi - lane_lo)).ok_or(Status::QV_ERROR_MALFORMED)?);
                }
            }
            c = c_end;
        }
        Ok(())
    }};
}

/// Basis bytes `block_loop` keeps in cache while it runs every state over them: half of
/// a 32 KiB L1 data cache, the rest for the output and the rest positions.
const CHUNK_BYTES: usize = 16 * 1024;

/// A whole block's 8 xyz points.
type Points = [f32; 3 * BLOCK];

/// Exactly 16 xyz points as the two blocks' 8 each.
#[inline(always)]
fn halves(xyz: &[f32]) -> QvResult<(&Points, &Points)> {
    let (a, b) = xyz.split_first_chunk::<{ 3 * BLOCK }>().ok_or(Status::QV_ERROR_MALFORMED)?;
    Ok((a, b.try_into().map_err(|_| Status::QV_ERROR_MALFORMED)?))
}

/// `halves`, writable.
#[inline(always)]
fn halves_mut(xyz: &mut [f32]) -> QvResult<(&mut Points, &mut Points)> {
    let (a, b) = xyz.split_first_chunk_mut::<{ 3 * BLOCK }>().ok_or(Status::QV_ERROR_MALFORMED)?;
    Ok((a, b.try_into().map_err(|_| Status::QV_ERROR_MALFORMED)?))
}

/// A pair kernel from a whole-block kernel: one block after the other.
#[inline(always)]
fn one_then_other<T>(whole: impl Fn(&[T], &[f32], &Points, &mut Points), u: &[T], q: &[f32], rest: [&Points; 2], out: [&mut Points; 2]) {
    let (u0, u1) = u.split_at(u.len() / 2);
    let [o0, o1] = out;
    whole(u0, q, rest[0], o0);
    whole(u1, q, rest[1], o1);
}

/// xyz triples of lanes [lane_lo, ..) into lanes (the others zero).
#[inline(always)]
fn gather(xyz: &[f32], lane_lo: usize) -> Lanes {
    let mut start: Lanes = [[0.0; BLOCK]; 3];
    if let (0, Ok(all)) = (lane_lo, <&[f32; 3 * BLOCK]>::try_from(xyz)) {
        for lane in 0..BLOCK {
            for axis in 0..3 {
                start[axis][lane] = all[3 * lane + axis];
            }
        }
        return start;
    }
    for (lane, p0) in (lane_lo..BLOCK).zip(xyz.chunks_exact(3)) {
        for axis in 0..3 {
            start[axis][lane] = p0[axis];
        }
    }
    start
}

/// Lanes [lane_lo, ..) back to xyz triples.
#[inline(always)]
fn scatter(lanes: &Lanes, lane_lo: usize, xyz: &mut [f32]) {
    if let (0, Ok(all)) = (lane_lo, <&mut [f32; 3 * BLOCK]>::try_from(&mut *xyz)) {
        for lane in 0..BLOCK {
            for axis in 0..3 {
                all[3 * lane + axis] = lanes[axis][lane];
            }
        }
        return;
    }
    for (lane, p) in (lane_lo..BLOCK).zip(xyz.chunks_exact_mut(3)) {
        for axis in 0..3 {
            p[axis] = lanes[axis][lane];
        }
    }
}

#[cfg_attr(all(target_arch = "x86_64", not(test)), allow(dead_code))]
mod portable;

#[cfg(target_arch = "x86_64")]
mod x86;

/// IEEE binary16 to binary32 for finite values (the only ones a validated basis holds),
/// exact for normals, subnormals and zeros, in three vectorisable operations: the
/// magnitude's bits moved into an f32 and scaled by 2¹¹² (exact: a power of two), the
/// sign put back.
#[inline(always)]
fn decode_f16(h: u16) -> f32 {
    const SCALE: f32 = 5.192_297e33; // 2^112
    let magnitude = f32::from_bits(((h & 0x7FFF) as u32) << 13) * SCALE;
    f32::from_bits(magnitude.to_bits() | (((h & 0x8000) as u32) << 16))
}

/// What the CPU offers beyond the target's baseline, read once with `cpuid`.
#[cfg(target_arch = "x86_64")]
pub(crate) mod cpu {
    use core::sync::atomic::{AtomicU8, Ordering};

    const UNKNOWN: u8 = 0;
    const NO: u8 = 1;
    const YES: u8 = 2;
    static AVX: AtomicU8 = AtomicU8::new(UNKNOWN);

    /// AVX and F16C usable: the CPU has both and the OS saves the YMM registers (XCR0
    /// bits 1 and 2).
    pub fn has_avx_f16c() -> bool {
        match AVX.load(Ordering::Relaxed) {
            YES => true,
            NO => false,
            _ => {
                let yes = detect();
                AVX.store(if yes { YES } else { NO }, Ordering::Relaxed);
                yes
            }
        }
    }

    fn detect() -> bool {
        use core::arch::x86_64::{__cpuid, _xgetbv};
        let leaf1 = __cpuid(1);
        let (osxsave, avx, f16c) = (leaf1.ecx & (1 << 27) != 0, leaf1.ecx & (1 << 28) != 0, leaf1.ecx & (1 << 29) != 0);
        if !(osxsave && avx && f16c) {
            return false;
        }
        // SAFETY: OSXSAVE set means the OS enabled XGETBV.
        let xcr0 = unsafe { _xgetbv(0) };
        xcr0 & 0b110 == 0b110
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kernel (portable, SSE2, AVX) gives the same bits, for one state and for
    /// several, on ranges that start and end inside blocks.
    #[test]
    fn every_kernel_gives_the_same_bits_for_any_range_and_any_number_of_states() {
        // 5 modes and 17 (above PAIRED_F16_MODES, where f16 pairs go one block at a time).
        for r in [5usize, 17] {
            every_kernel_gives_the_same_bits_at(r);
        }
    }

    fn every_kernel_gives_the_same_bits_at(r: usize) {
        const MAX_R: usize = 17;
        let vertices = 37usize;
        let blocks = vertices.div_ceil(BLOCK);
        let mut bits = crate::test_rng::xorshift(7);
        let mut next = || (bits() as f32 / u32::MAX as f32 - 0.5) * 4.0;
        let basis: [f32; 5 * 3 * BLOCK * MAX_R] = core::array::from_fn(|_| next());
        // Finite halves of both signs (exponent field below 31).
        let halves: [u16; 5 * 3 * BLOCK * MAX_R] = core::array::from_fn(|k| (k as u16).wrapping_mul(40503) & 0xFBFF);
        let rest: [f32; 3 * 37] = core::array::from_fn(|_| next());
        let states: [[f32; MAX_R]; 7] = core::array::from_fn(|_| core::array::from_fn(|_| next()));
        let (basis, halves) = (&basis[..blocks * r * 3 * BLOCK], &halves[..blocks * r * 3 * BLOCK]);
        for (first, n) in [(0usize, vertices), (3, 30), (9, 2), (17, 1), (5, 11)] {
            for count in [1usize, 2, 3, 5, 7] {
                let refs: [&[f32]; 7] = core::array::from_fn(|k| &states[k][..r]);
                let rest = &rest[3 * first..3 * (first + n)];
                for blocks in [Blocks::F32(basis), Blocks::F16(halves)] {
                    let job = Job { blocks, r, rest, states: &refs[..count], first, n, stride: 3 * n + 1 };
                    let len = (count - 1) * job.stride + 3 * n;
                    let mut want = [0.0f32; 7 * (3 * 37 + 1)];
                    portable::blocked(&job, &mut want[..len]).unwrap();
                    #[cfg(target_arch = "x86_64")]
                    {
                        let mut sse2 = [0.0f32; 7 * (3 * 37 + 1)];
                        x86::blocked_sse2(&job, &mut sse2[..len]).unwrap();
                        assert_eq!(sse2.map(f32::to_bits), want.map(f32::to_bits), "SSE2, vertices {first}+{n}, {count} states");
                    }
                    #[cfg(target_arch = "x86_64")]
                    if cpu::has_avx_f16c() {
                        let mut avx = [0.0f32; 7 * (3 * 37 + 1)];
                        // SAFETY: AVX and F16C detected just above.
                        unsafe { x86::blocked_avx(&job, &mut avx[..len]) }.unwrap();
                        assert_eq!(avx.map(f32::to_bits), want.map(f32::to_bits), "AVX, vertices {first}+{n}, {count} states");
                    }
                    // Lane by lane, as single vertices and pairs are reconstructed.
                    let mut alone = [0.0f32; 7 * (3 * 37 + 1)];
                    lanes_alone(blocks, r, rest, &refs[..count], first, n, &mut alone[..len], job.stride).unwrap();
                    assert_eq!(alone.map(f32::to_bits), want.map(f32::to_bits), "lane by lane, vertices {first}+{n}, {count} states");
                    // One state alone: the scalar sum, mode by mode.
                    let (q, v) = (&states[0], first + n / 2);
                    let (b, lane) = (v / BLOCK, v % BLOCK);
                    let x = (0..r).fold(rest[3 * (v - first)], |x, i| {
                        let u = match blocks {
                            Blocks::F32(u) => u[((b * r + i) * 3) * BLOCK + lane],
                            Blocks::F16(u) => decode_f16(u[((b * r + i) * 3) * BLOCK + lane]),
                        };
                        x + u * q[i]
                    });
                    assert_eq!(want[3 * (v - first)].to_bits(), x.to_bits());
                }
            }
        }
    }

    #[test]
    fn f16_decoding_matches_the_reference_for_every_finite_value() {
        for h in 0..=u16::MAX {
            if (h >> 10) & 0x1F != 0x1F {
                assert_eq!(decode_f16(h).to_bits(), crate::bytes::f16_to_f32(h).to_bits(), "{h:#06x}");
            }
        }
    }
}
