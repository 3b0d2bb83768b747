//! The required sections: counts, geometry, palette tables, start states and the
//! trajectory samples in the chosen encoding (with their fixed16 scales).

use quaver::format::Encoding;
use quaver::sections::{basis, excitations, forces, irfs, meta, rest, scales, starts, trajectory, velocities};

use super::{f32_bytes, fail, u32_bytes, BasisLayout, Context, Entry, IrfData, PackError, PortraitData, Section};

/// The bytes of required section `tag`, or `None` when this portrait has none of it
/// (`QSCL` outside fixed16).
pub(super) fn encode(tag: u32, cx: &Context<'_>, written: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let data = cx.data;
    let r = data.reduced_dim;
    let bytes = match tag {
        meta::TAG => meta_section(cx),
        rest::TAG => f32_bytes(&data.rest_positions),
        basis::TAG if cx.options.basis == BasisLayout::Vertex => f32_bytes(&data.basis),
        basis::TAG => return Ok(None),
        basis::BLOCKED_TAG => match cx.options.basis {
            BasisLayout::Vertex => return Ok(None),
            BasisLayout::Blocked => blocked_basis(data, basis::ELEMENT_F32),
            BasisLayout::BlockedF16 => blocked_basis(data, basis::ELEMENT_F16),
        },
        forces::TAG => {
            let mut records = Vec::new();
            for k in 0..data.forces.len() as u32 {
                let (first, count) = range_of(cx, Entry::Continuation(k));
                records.extend([first, count, 0, 0]);
            }
            let mut bytes = u32_bytes(&records);
            bytes.extend(f32_bytes(&data.forces.iter().flat_map(|f| f.rest_q.iter().copied()).collect::<Vec<_>>()));
            bytes
        }
        excitations::TAG => {
            let mut records = Vec::new();
            for (e, x) in data.excitations.iter().enumerate() {
                let (first, count) = range_of(cx, Entry::Excitation(e as u32));
                records.extend([x.force, first, count, x.duration_s.to_bits()]);
            }
            u32_bytes(&records)
        }
        irfs::TAG => {
            let e_count = data.excitations.len() as u32;
            let mut records = Vec::new();
            let mut sample_first = 0u32;
            for irf in &cx.irfs {
                let n = (irf.q.len() / r) as u32;
                let entry = match irf.entry {
                    Entry::Excitation(e) => e,
                    Entry::Continuation(k) => e_count + k,
                };
                records.extend([sample_first, n, entry, 0]);
                sample_first += n;
            }
            u32_bytes(&records)
        }
        starts::TAG => f32_bytes(&cx.irfs.iter().flat_map(|i| i.start.iter().copied()).collect::<Vec<_>>()),
        trajectory::TAG => samples(cx, |irf| &irf.q),
        scales::TAG => {
            if cx.options.encoding != Encoding::Fixed16 {
                return Ok(None);
            }
            // r scales for q, then r for q̇ (zero when no `TVEL` was written).
            let with_velocities = written.iter().any(|s| s.tag == velocities::TAG);
            let mut floats = Vec::with_capacity(cx.irfs.len() * 2 * r);
            for irf in &cx.irfs {
                floats.extend(fixed16_scales(&irf.q, r));
                floats.extend(if with_velocities { fixed16_scales(&irf.qdot, r) } else { vec![0.0; r] });
            }
            f32_bytes(&floats)
        }
        _ => return fail(format!("no writer for section {:?}", String::from_utf8_lossy(&tag.to_le_bytes()))),
    };
    Ok(Some(bytes))
}

/// `BBLK`: the vertex-major basis regrouped into blocks of 8 vertices,
/// [block][mode][xyz][lane], the last block padded with zeros; f16 rounds to nearest.
fn blocked_basis(data: &PortraitData, element: u32) -> Vec<u8> {
    let (r, v) = (data.reduced_dim, data.rest_positions.len() / 3);
    let b = basis::BLOCK;
    let mut values = vec![0.0f32; v.div_ceil(b) * r * 3 * b];
    for vertex in 0..v {
        for mode in 0..r {
            for axis in 0..3 {
                values[(((vertex / b) * r + mode) * 3 + axis) * b + vertex % b] = data.basis[(vertex * r + mode) * 3 + axis];
            }
        }
    }
    let mut out = u32_bytes(&[b as u32, element, 0, 0]);
    match element {
        basis::ELEMENT_F16 => out.extend(values.iter().flat_map(|&x| half::f16::from_f32(x).to_bits().to_le_bytes())),
        _ => out.extend(f32_bytes(&values)),
    }
    out
}

fn meta_section(cx: &Context<'_>) -> Vec<u8> {
    use quaver::sections::meta::field;
    let data = cx.data;
    let r = data.reduced_dim;
    let sample_count: usize = cx.irfs.iter().map(|i| i.q.len() / r).sum();
    let mut b = vec![0u8; field::SIZE];
    let mut put = |at: usize, v: u32| b[at..at + 4].copy_from_slice(&v.to_le_bytes());
    put(field::VERTEX_COUNT, (data.rest_positions.len() / 3) as u32);
    put(field::REDUCED_DIM, r as u32);
    put(field::EXCITATION_COUNT, data.excitations.len() as u32);
    put(field::FORCE_COUNT, data.forces.len() as u32);
    put(field::IRF_COUNT, cx.irfs.len() as u32);
    put(field::SAMPLE_COUNT, sample_count as u32);
    put(field::SAMPLE_DT_S, data.sample_dt_s.to_bits());
    put(field::TAU_C_S, data.tau_c_s.to_bits());
    put(field::LAMBDA_PER_S, data.lambda_per_s.to_bits());
    put(field::REST_TOLERANCE, data.rest_tolerance.to_bits());
    put(field::ENCODING, cx.options.encoding as u32);
    put(field::UP_AXIS, data.up as u32);
    b
}

/// (first, count) of the stored IRFs of `entry`; (0, 0) when it has none.
fn range_of(cx: &Context<'_>, entry: Entry) -> (u32, u32) {
    let first = cx.irfs.iter().position(|i| i.entry == entry).unwrap_or(0) as u32;
    let count = cx.irfs.iter().filter(|i| i.entry == entry).count() as u32;
    (if count == 0 { 0 } else { first }, count)
}

/// One kind of sample (q or q̇) of every IRF, in the portrait's encoding.
pub(super) fn samples(cx: &Context<'_>, values: impl Fn(&IrfData) -> &Vec<f32>) -> Vec<u8> {
    let r = cx.data.reduced_dim;
    let mut out = Vec::new();
    for irf in &cx.irfs {
        let samples = values(irf);
        match cx.options.encoding {
            Encoding::F32 => out.extend(f32_bytes(samples)),
            Encoding::F16 => out.extend(samples.iter().flat_map(|&x| half::f16::from_f32(x).to_bits().to_le_bytes())),
            Encoding::Fixed16 => {
                let scale = fixed16_scales(samples, r);
                for row in samples.chunks_exact(r) {
                    for (x, s) in row.iter().zip(&scale) {
                        let raw = if *s == 0.0 { 0 } else { (x / s).round().clamp(-32767.0, 32767.0) as i16 };
                        out.extend(raw.to_le_bytes());
                    }
                }
            }
        }
    }
    out
}

/// Per-coordinate scales that map the largest |value| of one IRF to ±32767.
fn fixed16_scales(samples: &[f32], r: usize) -> Vec<f32> {
    let mut peak = vec![0.0f32; r];
    for row in samples.chunks_exact(r) {
        for (p, x) in peak.iter_mut().zip(row) {
            *p = p.max(x.abs());
        }
    }
    peak.iter().map(|p| p / 32767.0).collect()
}
