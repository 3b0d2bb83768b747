//! Writes portrait format v1 (docs/FORMAT.md) from a tabulated phase portrait: the
//! required sections (`core`), then each optional section that is asked for, by its own
//! writer module, in the order of the player's `sections::REGISTRY`. The reader is
//! `quaver::Portrait`; tests hold the two to one another.

mod assemble;
mod bounds;
mod core;
pub mod hits;
pub mod lookup_index;
mod mixes;
mod names;
mod normal_basis;
pub mod render;
pub mod ring;
mod strengths;
pub mod transfer;
mod transport;
mod triangles;
mod velocities;

use std::collections::BTreeMap;

use quaver::format::{Encoding, FLAG_REQUIRED};
use quaver::sections::REGISTRY;

pub use assemble::{assemble, seal, section_table, without_section};
pub use normal_basis::normal_basis;

/// The writers of the optional sections. Every optional tag of the player's registry
/// has exactly one (a test checks).
pub const OPTIONAL: [Writer; 17] = [
    velocities::WRITER,
    names::WRITER,
    triangles::WRITER,
    normal_basis::WRITER,
    bounds::WRITER,
    lookup_index::WRITER,
    transport::WRITER,
    strengths::WRITER,
    transfer::WRITER,
    mixes::WRITER,
    render::MATERIALS,
    render::NORMALS,
    render::TANGENTS,
    render::TEXCOORDS,
    render::COLORS,
    ring::WRITER,
    hits::WRITER,
];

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
    /// (first entry of its strength family, strength it was baked with), for an
    /// excitation baked at several strengths; `None` = alone, strength 1.
    pub strength: Option<(u32, f32)>,
    /// (a, b, w) for an entry baked with (1 − w) Δv_a + w Δv_b (a mix level); `None` for
    /// any other.
    pub mix: Option<(u32, u32, f32)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ForceData {
    /// Reduced rest state q of R_k, r floats.
    pub rest_q: Vec<f32>,
    /// The linear dynamics about R_k as `LTRN` stores them (r × (4 + r) floats, see
    /// `crate::transport`), or empty when the simulator could not linearise.
    pub transport: Vec<f32>,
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
    /// Radiance transfer at the render vertices, when the bake computed it.
    pub transfer: Option<transfer::TransferData>,
    /// Which way is up in the portrait's frame (`META`).
    pub up: quaver::sections::meta::UpAxis,
    /// The render asset's primitives, material names and rest attributes, when the
    /// scene's mesh is one.
    pub render: Option<render::RenderMesh>,
    /// Where each excitation lands (`HITS`), one per excitation, at strength 1.
    pub hits: Option<Vec<quaver::sections::hits::Landing>>,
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
            if !f.transport.is_empty() && f.transport.len() != r * (4 + r) {
                return fail(format!("forces[{k}].transport has {} floats, expected r × (4 + r) = {}", f.transport.len(), r * (4 + r)));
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
            if let Some((family, strength)) = x.strength {
                let head = self.excitations.get(family as usize);
                if head.and_then(|h| h.strength).map(|(f, _)| f) != Some(family) || head.map(|h| h.force) != Some(x.force) {
                    return fail(format!("excitations[{e}].strength: family {family} is not an entry of the same force that heads its own family"));
                }
                if !(strength > 0.0 && strength <= 1.0e6) || self.excitations[..e].iter().any(|o| o.strength == x.strength) {
                    return fail(format!("excitations[{e}].strength = {strength}: must be in (0, 1e6] and unique within its family"));
                }
            }
        }
        for (e, x) in self.excitations.iter().enumerate() {
            let Some((a, b, w)) = x.mix else { continue };
            let end = |i: u32| self.excitations.get(i as usize).filter(|o| o.mix.is_none() && o.force == x.force);
            if a == b || end(a).is_none() || end(b).is_none() {
                return fail(format!("excitations[{e}].mix: {a} and {b} must be two entries of its force that are not mix levels"));
            }
            let twin = self.excitations[..e].iter().any(|o| o.mix == Some((a, b, w)) || o.mix == Some((b, a, 1.0 - w)));
            if !(w > 0.0 && w < 1.0) || twin {
                return fail(format!("excitations[{e}].mix weight {w}: must be in (0, 1) and unique for its pair"));
            }
        }
        if self.excitations.iter().any(|x| x.mix.is_some()) && self.excitations.len() > quaver::sections::mixes::MAX_ENTRIES as usize {
            return fail(format!("{} excitations with mix levels; at most {}", self.excitations.len(), quaver::sections::mixes::MAX_ENTRIES));
        }
        if self.excitations.iter().any(|x| x.strength.is_some()) && self.excitations.len() > quaver::sections::strengths::MAX_ENTRIES as usize {
            return fail(format!("{} excitations with strength families; at most {}", self.excitations.len(), quaver::sections::strengths::MAX_ENTRIES));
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
        // `TRIS` lists each triangle once for each corner; one that repeats a corner (zero
        // area) has no such list.
        if let Some(t) = self.triangles.iter().position(|&[a, b, c]| a == b || b == c || a == c) {
            return fail(format!("triangles[{t}] = {:?} repeats a corner (a zero-area triangle); leave it out", self.triangles[t]));
        }
        if let Some(t) = &self.transfer {
            let f = transfer::feature_count(r, t.order);
            let shape = matches!(t.channels, 1 | 4) && (1..=transfer::MAX_RANK).contains(&t.rank) && matches!(t.order, 1 | 2);
            if !shape || t.q0.len() != r || t.rest.len() != v * t.channels || t.basis.len() != v * t.channels * t.rank || t.map.len() != t.rank * f {
                return fail(format!(
                    "transfer: {} channels, rank {}, order {} do not match its arrays (q0 {}, rest {}, basis {}, map {})",
                    t.channels,
                    t.rank,
                    t.order,
                    t.q0.len(),
                    t.rest.len(),
                    t.basis.len(),
                    t.map.len()
                ));
            }
            if t.order == 2 && r > quaver::sections::transfer::MAX_QUADRATIC_DIM as usize {
                return fail(format!("transfer: a quadratic map needs r ≤ {}, r = {r}", quaver::sections::transfer::MAX_QUADRATIC_DIM));
            }
        }
        if let Some(render) = &self.render {
            render.check(v, &self.triangles)?;
        }
        let all = [&self.rest_positions, &self.basis]
            .into_iter()
            .chain(self.forces.iter().map(|f| &f.transport))
            .chain(self.irfs.iter().flat_map(|i| [&i.start, &i.q, &i.qdot]))
            .chain(self.transfer.iter().flat_map(|t| [&t.q0, &t.rest, &t.basis, &t.map]));
        if all.flat_map(|v| v.iter()).any(|x| !x.is_finite()) {
            return fail("a stored value is NaN or infinite".into());
        }
        Ok(())
    }
}

/// Whether to write an optional section.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    Off,
    On,
    /// The writer decides from the data (a lookup index only where it pays, say).
    Auto,
}

impl Choice {
    /// From a scene's `[output]` value: `true`, `false` or `"auto"`.
    pub fn parse(value: &toml::Value) -> Option<Self> {
        match value {
            toml::Value::Boolean(true) => Some(Self::On),
            toml::Value::Boolean(false) => Some(Self::Off),
            toml::Value::String(s) if s == "auto" => Some(Self::Auto),
            _ => None,
        }
    }
}

/// One optional section's writer.
#[derive(Clone, Copy)]
pub struct Writer {
    pub tag: u32,
    /// Its key in a scene's `[output]` table (docs/SCENE.md), and the default there.
    pub key: &'static str,
    pub scene_default: Choice,
    /// Whether `Auto` is a meaningful choice for it.
    pub accepts_auto: bool,
    /// The section's bytes, or `None` when there is nothing to write (no triangles, or
    /// `Auto` decided against it). `written` holds the sections laid out before it.
    pub encode: Encoder,
}

/// A section writer: the bytes, or `None` for nothing to write.
pub type Encoder = fn(&Context<'_>, Choice, &[Section]) -> Result<Option<Vec<u8>>, PackError>;

/// The writer of optional section `tag`.
pub fn writer(tag: u32) -> Option<&'static Writer> {
    OPTIONAL.iter().find(|w| w.tag == tag)
}

/// How the basis U is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BasisLayout {
    /// `BASI`: [vertex][mode][xyz] f32, as format v1.0 (and the `qv_basis` struct) has it.
    Vertex,
    /// `BBLK`: blocks of 8 vertices, [block][mode][xyz][lane], f32: what SIMD
    /// reconstruction reads fastest.
    Blocked,
    /// `BBLK` in f16: half the bytes a memory-bound frame reads.
    BlockedF16,
}

/// How to store trajectories and the basis, and which optional sections to write.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PackOptions {
    pub encoding: Encoding,
    pub basis: BasisLayout,
    /// By tag; a missing tag is `Off`.
    choices: BTreeMap<u32, Choice>,
}

impl Default for PackOptions {
    /// What format v1.0 has: f32, velocities and names. Scenes add the renderer
    /// sections by default (docs/SCENE.md).
    fn default() -> Self {
        Self::none().with(quaver::sections::velocities::TAG).with(quaver::sections::names::TAG)
    }
}

impl PackOptions {
    /// The required sections only, f32.
    pub fn none() -> Self {
        Self { encoding: Encoding::F32, basis: BasisLayout::Vertex, choices: BTreeMap::new() }
    }

    /// Every optional section.
    pub fn all() -> Self {
        OPTIONAL.iter().fold(Self::none(), |o, w| o.with(w.tag))
    }

    pub fn with_encoding(mut self, encoding: Encoding) -> Self {
        self.encoding = encoding;
        self
    }

    pub fn with_basis(mut self, basis: BasisLayout) -> Self {
        self.basis = basis;
        self
    }

    pub fn with(self, tag: u32) -> Self {
        self.choose(tag, Choice::On)
    }

    pub fn without(self, tag: u32) -> Self {
        self.choose(tag, Choice::Off)
    }

    pub fn choose(mut self, tag: u32, choice: Choice) -> Self {
        self.choices.insert(tag, choice);
        self
    }

    pub fn choice(&self, tag: u32) -> Choice {
        self.choices.get(&tag).copied().unwrap_or(Choice::Off)
    }
}

/// What every section writer reads: the data, the options, and the IRFs in the order
/// the portrait stores them: by palette entry, stably, except that an entry with a
/// lookup tree is in the tree's leaf order (`lookup`).
pub struct Context<'a> {
    pub data: &'a PortraitData,
    pub options: &'a PackOptions,
    pub irfs: Vec<&'a IrfData>,
    /// The lookup trees, when `LKIX` is written.
    pub lookup: Option<lookup_index::Plan>,
}

impl Context<'_> {
    /// A portrait of the sections written so far, opened by the player (for sections
    /// computed from what the player itself reconstructs).
    pub fn open_so_far(&self, written: &[Section]) -> Result<crate::aligned::AlignedBytes, PackError> {
        let bytes = crate::aligned::AlignedBytes::new(&assemble::assemble(written));
        match quaver::Portrait::open(&bytes) {
            Ok(_) => Ok(bytes),
            Err(s) => fail(format!("the portrait of the sections before does not open: {s}")),
        }
    }
}

/// One section to write: tag, flags, contents.
#[derive(Clone, Debug)]
pub struct Section {
    pub tag: u32,
    pub flags: u32,
    pub bytes: Vec<u8>,
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn u32_bytes(values: &[u32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Packs `data` into portrait bytes, stamped with the highest format minor among the
/// sections written. The same data and options give the same bytes.
pub fn write(data: &PortraitData, options: &PackOptions) -> Result<Vec<u8>, PackError> {
    data.check()?;
    let mut irfs: Vec<&IrfData> = data.irfs.iter().collect();
    irfs.sort_by_key(|irf| irf.entry); // stable: keeps the bake's order per entry
    let mut context = Context { data, options, irfs, lookup: None };
    // The lookup trees decide the order of IRFs within their entries, which every
    // section below follows.
    context.lookup = lookup_index::plan(&mut context, options.choice(quaver::sections::lookup_index::TAG));
    let mut sections: Vec<Section> = Vec::new();
    for info in &REGISTRY {
        let bytes = match writer(info.tag) {
            Some(w) => match options.choice(info.tag) {
                Choice::Off => None,
                choice => (w.encode)(&context, choice, &sections)?,
            },
            None => core::encode(info.tag, &context, &sections)?,
        };
        if let Some(bytes) = bytes {
            sections.push(Section { tag: info.tag, flags: if info.required { FLAG_REQUIRED } else { 0 }, bytes });
        }
    }
    Ok(assemble::assemble(&sections))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A triangle that repeats a corner is refused by name, not written into a `TRIS`
    /// the player would reject.
    #[test]
    fn a_triangle_with_a_repeated_corner_is_refused() {
        let (mut data, _) = crate::synthetic::synthetic(&crate::synthetic::SyntheticSpec::default());
        data.triangles = vec![[0, 1, 2], [3, 4, 3]];
        let error = write(&data, &PackOptions::default()).unwrap_err().to_string();
        assert!(error.contains("triangles[1] = [3, 4, 3] repeats a corner"), "{error}");
        data.triangles.pop();
        assert!(write(&data, &PackOptions::default()).is_ok());
    }

    #[test]
    fn every_optional_section_of_the_registry_has_one_writer() {
        for info in &REGISTRY {
            let writers = OPTIONAL.iter().filter(|w| w.tag == info.tag).count();
            assert_eq!(writers, usize::from(!info.required), "section {:?}", info.name());
        }
        for w in &OPTIONAL {
            assert!(quaver::sections::info(w.tag).is_some_and(|i| !i.required), "writer {} for an unknown or required tag", w.key);
        }
    }
}
