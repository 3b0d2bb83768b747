//! `NBAS`: the linear normal basis, for normals in a vertex shader (or cheap CPU normals
//! without `TRIS`).

use super::{f32_bytes, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer =
    Writer { tag: quaver::sections::normal_basis::TAG, key: "normal_basis", scene_default: Choice::Off, accepts_auto: false, encode };

fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let data = cx.data;
    if data.triangles.is_empty() {
        return Ok(None);
    }
    let (mut floats, derivatives) = normal_basis(&data.rest_positions, &data.basis, data.reduced_dim, &data.triangles);
    floats.extend(derivatives);
    Ok(Some(f32_bytes(&floats)))
}

/// The linear normal basis of `NBAS`: per vertex the area-weighted normal sum at rest
/// n = Σ (b − a) × (c − a) over its triangles, and its exact derivative per mode,
/// ∂n/∂qᵢ = Σ (U_bi − U_ai) × (c − a) + (b − a) × (U_ci − U_ai) (the sum is quadratic in
/// q; the basis keeps its linear part). Returns ([V][3], [V][r][3]), unnormalised.
pub fn normal_basis(rest_positions: &[f32], basis: &[f32], r: usize, triangles: &[[u32; 3]]) -> (Vec<f32>, Vec<f32>) {
    let v = rest_positions.len() / 3;
    let p = |i: u32| -> [f64; 3] { std::array::from_fn(|a| rest_positions[3 * i as usize + a] as f64) };
    let u = |i: u32, mode: usize| -> [f64; 3] { std::array::from_fn(|a| basis[(i as usize * r + mode) * 3 + a] as f64) };
    let sub = |x: [f64; 3], y: [f64; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let cross = |x: [f64; 3], y: [f64; 3]| [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]];
    let mut rest = vec![0.0f64; 3 * v];
    let mut derivatives = vec![0.0f64; 3 * v * r];
    for &[a, b, c] in triangles {
        let (e1, e2) = (sub(p(b), p(a)), sub(p(c), p(a)));
        let n = cross(e1, e2);
        let dn: Vec<[f64; 3]> = (0..r)
            .map(|i| {
                let (d1, d2) = (sub(u(b, i), u(a, i)), sub(u(c, i), u(a, i)));
                let (x, y) = (cross(d1, e2), cross(e1, d2));
                [x[0] + y[0], x[1] + y[1], x[2] + y[2]]
            })
            .collect();
        for corner in [a, b, c] {
            let at = corner as usize;
            (0..3).for_each(|k| rest[3 * at + k] += n[k]);
            for (i, d) in dn.iter().enumerate() {
                (0..3).for_each(|k| derivatives[(at * r + i) * 3 + k] += d[k]);
            }
        }
    }
    (rest.iter().map(|&x| x as f32).collect(), derivatives.iter().map(|&x| x as f32).collect())
}
