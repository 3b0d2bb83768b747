//! Writes portrait format v1 (docs/FORMAT.md) from a tabulated phase portrait.
//! The reader is `quaver::Portrait`; tests hold the two to one another.

use quaver::format::{self, header, meta, tag, Encoding, FLAG_REQUIRED};

/// Which palette entry an IRF belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Entry {
    /// The IRF of an excitation (index into `PortraitData::excitations`).
    Excitation(u32),
    /// A continuation IRF of a force (index into `PortraitData::forces`).
    Continuation(u32),
}

/// One tabulated impulse response: start state and the sampled trajectory after it.
#[derive(Clone, Debug, PartialEq)]
pub struct IrfData {
    pub entry: Entry,
    /// (q, q̇) just before the impulse, 2r floats.
    pub start: Vec<f32>,
    /// q at each sample, r floats per sample; at least two samples.
    pub q: Vec<f32>,
    /// q̇ at each sample, same shape as `q`.
    pub qdot: Vec<f32>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ExcitationData {
    pub name: String,
    pub force: u32,
    pub duration_s: f32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ForceData {
    /// Reduced rest state q of R_k, r floats.
    pub rest_q: Vec<f32>,
}

/// Everything a portrait holds, in plain vectors.
#[derive(Clone, Debug, PartialEq)]
pub struct PortraitData {
    pub reduced_dim: usize,
    /// xyz per render vertex.
    pub rest_positions: Vec<f32>,
    /// Vertex-major basis: [vertex][mode][xyz].
    pub basis: Vec<f32>,
    pub sample_dt_s: f32,
    pub tau_c_s: f32,
    pub lambda_per_s: f32,
    pub rest_tolerance: f32,
    pub forces: Vec<ForceData>,
    pub excitations: Vec<ExcitationData>,
    pub irfs: Vec<IrfData>,
    /// Render triangles (vertex indices, counter-clockwise from outside); may be empty.
    pub triangles: Vec<[u32; 3]>,
}

/// Which optional parts to write, and how to store trajectories.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PackOptions {
    pub encoding: Encoding,
    /// Store q̇ samples (`TVEL`): cubic playback, about twice the trajectory bytes.
    pub velocities: bool,
    /// Store excitation names (`NAME`) for lookup by name.
    pub names: bool,
    /// Store the render triangles (`TRIS`) for `qv_player_normals`, when there are any.
    pub normals: bool,
    /// Store extents (`BNDS`) for `qv_player_bounds`.
    pub bounds: bool,
    /// Store the linear normal basis (`NBAS`) computed from the triangles, for normals
    /// on the GPU (or cheap CPU normals when `TRIS` is left out).
    pub normal_basis: bool,
}

impl Default for PackOptions {
    /// Everything format v1.0 has; the v1.1 sections for renderers are opt-in here
    /// (scenes turn them on by default, see docs/SCENE.md).
    fn default() -> Self {
        Self { encoding: Encoding::F32, velocities: true, names: true, normals: false, bounds: false, normal_basis: false }
    }
}

/// What is wrong with a `PortraitData`, naming the field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PackError(pub String);

impl std::fmt::Display for PackError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot pack portrait: {}", self.0)
    }
}

impl std::error::Error for PackError {}

fn fail<T>(message: String) -> Result<T, PackError> {
    Err(PackError(message))
}

/// One section to write: tag, flags, contents.
struct Section {
    tag: u32,
    flags: u32,
    bytes: Vec<u8>,
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn u32_bytes(values: &[u32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

impl PortraitData {
    fn check(&self) -> Result<(), PackError> {
        let r = self.reduced_dim;
        if r == 0 {
            return fail("reduced_dim is 0".into());
        }
        let v = self.rest_positions.len() / 3;
        if v == 0 || self.rest_positions.len() % 3 != 0 {
            return fail(format!("rest_positions has {} floats, not a positive multiple of 3", self.rest_positions.len()));
        }
        if self.basis.len() != v * r * 3 {
            return fail(format!("basis has {} floats, expected vertices × r × 3 = {}", self.basis.len(), v * r * 3));
        }
        if self.forces.is_empty() || self.excitations.is_empty() || self.irfs.is_empty() {
            return fail("forces, excitations and irfs must each be non-empty".into());
        }
        for (k, f) in self.forces.iter().enumerate() {
            if f.rest_q.len() != r {
                return fail(format!("forces[{k}].rest_q has {} floats, expected r = {r}", f.rest_q.len()));
            }
        }
        for (e, x) in self.excitations.iter().enumerate() {
            if x.force as usize >= self.forces.len() {
                return fail(format!("excitations[{e}].force = {} but there are {} forces", x.force, self.forces.len()));
            }
            if x.name.is_empty() || x.name.contains('\0') {
                return fail(format!("excitations[{e}].name must be non-empty and free of NUL"));
            }
            if !self.irfs.iter().any(|irf| irf.entry == Entry::Excitation(e as u32)) {
                return fail(format!("excitations[{e}] ({}) has no IRF", x.name));
            }
        }
        for (j, irf) in self.irfs.iter().enumerate() {
            let bad_entry = match irf.entry {
                Entry::Excitation(e) => e as usize >= self.excitations.len(),
                Entry::Continuation(k) => k as usize >= self.forces.len(),
            };
            if bad_entry {
                return fail(format!("irfs[{j}].entry {:?} is out of range", irf.entry));
            }
            if irf.start.len() != 2 * r || irf.q.len() % r != 0 || irf.q.len() < 2 * r || irf.qdot.len() != irf.q.len() {
                return fail(format!("irfs[{j}]: start needs 2r floats, q and qdot at least two samples of r floats each"));
            }
        }
        if let Some(t) = self.triangles.iter().position(|t| t.iter().any(|&i| i as usize >= v)) {
            return fail(format!("triangles[{t}] = {:?} names a vertex past the {v} render vertices", self.triangles[t]));
        }
        let all = [&self.rest_positions, &self.basis].into_iter().chain(self.irfs.iter().flat_map(|i| [&i.start, &i.q, &i.qdot]));
        if all.flat_map(|v| v.iter()).any(|x| !x.is_finite()) {
            return fail("a stored value is NaN or infinite".into());
        }
        Ok(())
    }
}

/// Packs `data` into portrait bytes. The same data and options give the same bytes.
pub fn write(data: &PortraitData, options: PackOptions) -> Result<Vec<u8>, PackError> {
    data.check()?;
    let r = data.reduced_dim;
    let mut order: Vec<usize> = (0..data.irfs.len()).collect();
    order.sort_by_key(|&j| data.irfs[j].entry); // stable: keeps the bake's order per entry
    let irfs: Vec<&IrfData> = order.iter().map(|&j| &data.irfs[j]).collect();
    let first_of = |entry: Entry| irfs.iter().position(|i| i.entry == entry).unwrap_or(0) as u32;
    let count_of = |entry: Entry| irfs.iter().filter(|i| i.entry == entry).count() as u32;
    let e_count = data.excitations.len() as u32;

    let sample_count: usize = irfs.iter().map(|i| i.q.len() / r).sum();
    let mut meta_bytes = vec![0u8; meta::SIZE];
    let put = |b: &mut Vec<u8>, at: usize, v: u32| b[at..at + 4].copy_from_slice(&v.to_le_bytes());
    put(&mut meta_bytes, meta::VERTEX_COUNT, (data.rest_positions.len() / 3) as u32);
    put(&mut meta_bytes, meta::REDUCED_DIM, r as u32);
    put(&mut meta_bytes, meta::EXCITATION_COUNT, e_count);
    put(&mut meta_bytes, meta::FORCE_COUNT, data.forces.len() as u32);
    put(&mut meta_bytes, meta::IRF_COUNT, irfs.len() as u32);
    put(&mut meta_bytes, meta::SAMPLE_COUNT, sample_count as u32);
    put(&mut meta_bytes, meta::SAMPLE_DT_S, data.sample_dt_s.to_bits());
    put(&mut meta_bytes, meta::TAU_C_S, data.tau_c_s.to_bits());
    put(&mut meta_bytes, meta::LAMBDA_PER_S, data.lambda_per_s.to_bits());
    put(&mut meta_bytes, meta::REST_TOLERANCE, data.rest_tolerance.to_bits());
    put(&mut meta_bytes, meta::ENCODING, options.encoding as u32);

    let mut forces = Vec::new();
    for k in 0..data.forces.len() as u32 {
        let c = Entry::Continuation(k);
        let count = count_of(c);
        forces.extend([if count == 0 { 0 } else { first_of(c) }, count, 0, 0]);
    }
    let mut forces = u32_bytes(&forces);
    forces.extend(f32_bytes(&data.forces.iter().flat_map(|f| f.rest_q.iter().copied()).collect::<Vec<_>>()));

    let mut excitations = Vec::new();
    for (e, x) in data.excitations.iter().enumerate() {
        let entry = Entry::Excitation(e as u32);
        excitations.extend([x.force, first_of(entry), count_of(entry), x.duration_s.to_bits()]);
    }

    let mut table = Vec::new();
    let mut sample_first = 0u32;
    for irf in &irfs {
        let n = (irf.q.len() / r) as u32;
        let entry = match irf.entry {
            Entry::Excitation(e) => e,
            Entry::Continuation(k) => e_count + k,
        };
        table.extend([sample_first, n, entry, 0]);
        sample_first += n;
    }
    let starts: Vec<f32> = irfs.iter().flat_map(|i| i.start.iter().copied()).collect();

    let mut scales = Vec::new();
    let encode = |values: &mut dyn Iterator<Item = (usize, &Vec<f32>)>, velocity: bool, scales: &mut Vec<f32>| -> Vec<u8> {
        let mut out = Vec::new();
        for (j, samples) in values {
            match options.encoding {
                Encoding::F32 => out.extend(f32_bytes(samples)),
                Encoding::F16 => out.extend(samples.iter().flat_map(|&x| half::f16::from_f32(x).to_bits().to_le_bytes())),
                Encoding::Fixed16 => {
                    let scale = fixed16_scales(samples, r);
                    let base = j * 2 * r + if velocity { r } else { 0 };
                    scales[base..base + r].copy_from_slice(&scale);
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
    };
    if options.encoding == Encoding::Fixed16 {
        scales = vec![0.0f32; irfs.len() * 2 * r];
    }
    let trajectory = encode(&mut irfs.iter().map(|i| &i.q).enumerate(), false, &mut scales);
    let velocities = options.velocities.then(|| encode(&mut irfs.iter().map(|i| &i.qdot).enumerate(), true, &mut scales));

    let required = |tag, bytes| Section { tag, flags: FLAG_REQUIRED, bytes };
    let mut sections = vec![
        required(tag::META, meta_bytes),
        required(tag::REST, f32_bytes(&data.rest_positions)),
        required(tag::BASIS, f32_bytes(&data.basis)),
        required(tag::FORCES, forces),
        required(tag::EXCITATIONS, u32_bytes(&excitations)),
        required(tag::IRFS, u32_bytes(&table)),
        required(tag::STARTS, f32_bytes(&starts)),
        required(tag::TRAJECTORY, trajectory),
    ];
    if let Some(v) = velocities {
        sections.push(Section { tag: tag::VELOCITIES, flags: 0, bytes: v });
    }
    if options.encoding == Encoding::Fixed16 {
        sections.push(required(tag::SCALES, f32_bytes(&scales)));
    }
    if options.names {
        sections.push(Section { tag: tag::NAMES, flags: 0, bytes: names_section(&data.excitations) });
    }
    let mut minor = 0;
    if options.normals && !data.triangles.is_empty() {
        sections.push(Section { tag: tag::TRIANGLES, flags: 0, bytes: triangles_section(&data.triangles, data.rest_positions.len() / 3) });
        minor = 1;
    }
    if options.normal_basis && !data.triangles.is_empty() {
        let (rest, derivatives) = normal_basis(&data.rest_positions, &data.basis, r, &data.triangles);
        let mut floats = rest;
        floats.extend(derivatives);
        sections.push(Section { tag: tag::NORMAL_BASIS, flags: 0, bytes: f32_bytes(&floats) });
        minor = 1;
    }
    if options.bounds {
        // Boxes of what the player itself reconstructs (decoded samples, f32 sums), so
        // they hold for every encoding exactly at the stored samples.
        let provisional = crate::aligned::AlignedBytes::new(&assemble(&sections, minor));
        let portrait = quaver::Portrait::open(&provisional).map_err(|s| PackError(format!("the portrait without bounds does not open: {s}")))?;
        sections.push(Section { tag: tag::BOUNDS, flags: 0, bytes: f32_bytes(&bounds_section(&portrait)) });
        minor = 1;
    }
    Ok(assemble(&sections, minor))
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

/// `TRIS`: count, corners, then each vertex's triangles as offsets and a list.
fn triangles_section(triangles: &[[u32; 3]], vertices: usize) -> Vec<u8> {
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); vertices];
    for (t, tri) in triangles.iter().enumerate() {
        for &v in tri {
            if around[v as usize].last() != Some(&(t as u32)) {
                around[v as usize].push(t as u32);
            }
        }
    }
    let mut words = vec![triangles.len() as u32];
    words.extend(triangles.iter().flatten());
    let mut offset = 0u32;
    words.push(0);
    for list in &around {
        offset += list.len() as u32;
        words.push(offset);
    }
    words.extend(around.iter().flatten());
    u32_bytes(&words)
}

/// `BNDS`: per-mode extents max_v |U_vi| per axis, then a box per force rest state and
/// per IRF over all its samples.
fn bounds_section(portrait: &quaver::Portrait<'_>) -> Vec<f32> {
    let m = portrait.meta();
    let (r, v) = (m.reduced_dim as usize, m.vertex_count as usize);
    let mut extent = vec![0.0f32; 3 * r];
    for row in portrait.basis().chunks_exact(3 * r) {
        extent.iter_mut().zip(row).for_each(|(e, u)| *e = e.max(u.abs()));
    }
    let mut xyz = vec![0.0f32; 3 * v];
    let mut box_of = |q: &[f32], b: &mut [f32; 6]| {
        quaver::reconstruct(portrait, q, 0, v as u32, &mut xyz).expect("an opened portrait reconstructs");
        for p in xyz.chunks_exact(3) {
            for a in 0..3 {
                b[a] = b[a].min(p[a]);
                b[a + 3] = b[a + 3].max(p[a]);
            }
        }
    };
    let empty = [f32::INFINITY, f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY];
    let mut out = extent;
    for k in 0..m.force_count {
        let mut b = empty;
        box_of(portrait.force_rest(k).expect("force in range"), &mut b);
        out.extend(b);
    }
    let mut q = vec![0.0f32; r];
    for j in 0..m.irf_count {
        let mut b = empty;
        for s in 0..portrait.irf(j).expect("irf in range").sample_count {
            portrait.sample(j, s, false, &mut q);
            box_of(&q, &mut b);
        }
        out.extend(b);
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

fn names_section(excitations: &[ExcitationData]) -> Vec<u8> {
    let mut offsets = vec![0u32];
    let mut text = Vec::new();
    for x in excitations {
        text.extend_from_slice(x.name.as_bytes());
        offsets.push(text.len() as u32);
    }
    let mut out = u32_bytes(&offsets);
    out.extend(text);
    out
}

fn pad_to_alignment(out: &mut Vec<u8>) {
    out.resize(out.len().next_multiple_of(format::SECTION_ALIGNMENT), 0);
}

/// Header (stamped with format version 1.`minor`), section table, sections (each
/// 16-aligned, zero padding), checksum.
fn assemble(sections: &[Section], minor: u16) -> Vec<u8> {
    let table_offset = format::HEADER_SIZE;
    let mut out = vec![0u8; table_offset + sections.len() * format::SECTION_ENTRY_SIZE];
    pad_to_alignment(&mut out);
    let mut entries = Vec::new();
    for s in sections {
        let offset = out.len();
        out.extend_from_slice(&s.bytes);
        pad_to_alignment(&mut out);
        entries.push((s.tag, s.flags, offset as u64, s.bytes.len() as u64));
    }
    for (i, (tag, flags, offset, size)) in entries.into_iter().enumerate() {
        let at = table_offset + i * format::SECTION_ENTRY_SIZE;
        out[at..at + 4].copy_from_slice(&tag.to_le_bytes());
        out[at + 4..at + 8].copy_from_slice(&flags.to_le_bytes());
        out[at + 8..at + 16].copy_from_slice(&offset.to_le_bytes());
        out[at + 16..at + 24].copy_from_slice(&size.to_le_bytes());
    }
    let total = out.len() as u64;
    out[header::MAGIC..header::MAGIC + 8].copy_from_slice(&format::MAGIC);
    out[header::MAJOR..header::MAJOR + 2].copy_from_slice(&format::VERSION_MAJOR.to_le_bytes());
    out[header::MINOR..header::MINOR + 2].copy_from_slice(&minor.to_le_bytes());
    out[header::HEADER_SIZE..header::HEADER_SIZE + 4].copy_from_slice(&(format::HEADER_SIZE as u32).to_le_bytes());
    out[header::TOTAL_SIZE..header::TOTAL_SIZE + 8].copy_from_slice(&total.to_le_bytes());
    out[header::CHECKSUM_ALGORITHM..header::CHECKSUM_ALGORITHM + 4].copy_from_slice(&format::CHECKSUM_CRC32C.to_le_bytes());
    out[header::SECTION_COUNT..header::SECTION_COUNT + 4].copy_from_slice(&(sections.len() as u32).to_le_bytes());
    out[header::SECTION_TABLE_OFFSET..header::SECTION_TABLE_OFFSET + 8].copy_from_slice(&(table_offset as u64).to_le_bytes());
    seal(&mut out);
    out
}

/// Recomputes the checksum of a portrait in place (tests use it to build files that are
/// structurally bad but pass the checksum).
pub fn seal(bytes: &mut [u8]) {
    let crc = format::portrait_checksum(bytes).expect("a portrait is longer than its header");
    bytes[header::CHECKSUM..header::CHECKSUM + 4].copy_from_slice(&crc.to_le_bytes());
}

/// Where each section lies: (tag as text, flags, offset, size), for `quaver inspect`
/// and for tests. Reads only the section table; `bytes` should be an opened portrait.
pub fn section_table(bytes: &[u8]) -> Vec<(String, u32, u64, u64)> {
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let dword = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
    let count = word(header::SECTION_COUNT) as usize;
    let table = dword(header::SECTION_TABLE_OFFSET) as usize;
    (0..count)
        .map(|i| {
            let at = table + i * format::SECTION_ENTRY_SIZE;
            let tag = String::from_utf8_lossy(&bytes[at..at + 4]).into_owned();
            (tag, word(at + 4), dword(at + 8), dword(at + 16))
        })
        .collect()
}
