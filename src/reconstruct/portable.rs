//! The kernel in plain Rust (what other targets compile, NEON on aarch64).

use super::*;

pub(super) fn blocked(job: &Job<'_, '_>, out: &mut [f32]) -> QvResult<()> {
    block_loop!(
        job,
        out,
        |u: &[f32], q, start| block(u, q, start, |x| x),
        |u: &[u16], q, start| block(u, q, start, decode_f16),
        |u: &[f32], q, rest: &[f32; 3 * BLOCK], out: &mut [f32; 3 * BLOCK]| scatter(&block(u, q, &gather(rest, 0), |x| x), 0, out),
        |u: &[u16], q, rest: &[f32; 3 * BLOCK], out: &mut [f32; 3 * BLOCK]| scatter(&block(u, q, &gather(rest, 0), decode_f16), 0, out),
        |u: &[f32], q, rest: [&Points; 2], out: [&mut Points; 2]| one_then_other(
            |u, q, rest, out| scatter(&block(u, q, &gather(rest, 0), |x| x), 0, out),
            u,
            q,
            rest,
            out
        ),
        |u: &[u16], q, rest: [&Points; 2], out: [&mut Points; 2]| one_then_other(
            |u, q, rest, out| scatter(&block(u, q, &gather(rest, 0), decode_f16), 0, out),
            u,
            q,
            rest,
            out
        )
    )
}

#[inline(always)]
fn block<T: Copy>(u: &[T], q: &[f32], start: &Lanes, decode: impl Fn(T) -> f32) -> Lanes {
    let mut lanes = *start;
    for (mode, &qi) in u.chunks_exact(3 * BLOCK).zip(q) {
        for (axis, sums) in lanes.iter_mut().enumerate() {
            for (lane, s) in sums.iter_mut().enumerate() {
                *s += decode(mode[axis * BLOCK + lane]) * qi;
            }
        }
    }
    lanes
}
