//! A validated, read-only view of a portrait blob (docs/FORMAT.md): `Portrait::open`
//! checks every byte once; afterwards every accessor is a bounds-checked slice read.

use crate::bytes::{f16_to_f32, f32_at, f32s, u16_at, u16s, u32_at, u32s, u64_at};
use crate::format::{self, header, limits, meta, tag, Encoding, RECORD_SIZE};
use crate::status::{QvResult, Status};
use crate::surface::{Bounds, Triangles};

/// Largest magnitude a stored float may have. It keeps U·q, distances and blends finite
/// for every reduced dimension the format allows (|U q| ≤ 1024 · 1e15 · 1e15 < f32::MAX).
pub const MAX_STORED_MAGNITUDE: f32 = 1.0e15;

/// How much `parse` checks.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Depth {
    /// Everything: checksum, every count, index and float. For untrusted bytes.
    Full,
    /// Header, section table and section sizes only: rebuilds the view of bytes that
    /// `Full` already accepted (the C ABI hands out the bytes themselves as the handle).
    Layout,
}

/// Counts and scalar parameters from the `META` section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Meta {
    pub vertex_count: u32,
    pub reduced_dim: u32,
    pub excitation_count: u32,
    pub force_count: u32,
    pub irf_count: u32,
    pub sample_count: u32,
    pub sample_dt_s: f32,
    /// Velocity weight of the lookup distance d² = |Δq|² + τ_c²|Δq̇|², in seconds.
    pub tau_c_s: f32,
    /// Decay rate of the mismatch blend e^(−λτ), per second.
    pub lambda_per_s: f32,
    /// The player stops once d(x, rest) falls below this (reduced units).
    pub rest_tolerance: f32,
    pub encoding: Encoding,
}

/// Stored trajectory values of one kind (positions q or velocities q̇).
#[derive(Clone, Copy)]
pub(crate) enum Samples<'a> {
    F32(&'a [f32]),
    /// f16 or fixed16, by `Meta::encoding`.
    Half(&'a [u16]),
}

/// One excitation: the force it switches to and its IRFs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Excitation {
    pub force: u32,
    pub irf_first: u32,
    pub irf_count: u32,
}

/// One IRF: its samples and the palette entry (excitation, or E + force) it belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Irf {
    pub sample_first: u32,
    pub sample_count: u32,
    pub entry: u32,
}

/// A validated portrait. Cheap to copy: it holds only slices of the caller's bytes.
#[derive(Clone, Copy)]
pub struct Portrait<'a> {
    bytes: &'a [u8],
    meta: Meta,
    rest: &'a [f32],
    basis: &'a [f32],
    forces: &'a [u32],
    force_rest: &'a [f32],
    excitations: &'a [u32],
    irfs: &'a [u32],
    starts: &'a [f32],
    trajectory: Samples<'a>,
    velocities: Option<Samples<'a>>,
    scales: &'a [f32],
    names: Option<&'a [u8]>,
    triangles: Option<Triangles<'a>>,
    bounds: Option<Bounds<'a>>,
    /// `NBAS`: raw rest normals [V][3], then their derivatives [V][r][3].
    normal_basis: Option<(&'a [f32], &'a [f32])>,
}

/// Byte ranges of the known sections, as found in the section table.
#[derive(Default)]
struct Sections<'a> {
    meta: Option<&'a [u8]>,
    rest: Option<&'a [u8]>,
    basis: Option<&'a [u8]>,
    forces: Option<&'a [u8]>,
    excitations: Option<&'a [u8]>,
    irfs: Option<&'a [u8]>,
    starts: Option<&'a [u8]>,
    trajectory: Option<&'a [u8]>,
    velocities: Option<&'a [u8]>,
    scales: Option<&'a [u8]>,
    names: Option<&'a [u8]>,
    triangles: Option<&'a [u8]>,
    bounds: Option<&'a [u8]>,
    normal_basis: Option<&'a [u8]>,
}

const MALFORMED: Status = Status::QV_ERROR_MALFORMED;

fn to_usize(v: u64) -> QvResult<usize> {
    usize::try_from(v).map_err(|_| MALFORMED)
}

/// `a * b * c` bytes as usize, or malformed on overflow.
fn product(factors: &[u64]) -> QvResult<usize> {
    let mut p: u64 = 1;
    for &f in factors {
        p = p.checked_mul(f).ok_or(MALFORMED)?;
    }
    to_usize(p)
}

fn exact<'a>(section: Option<&'a [u8]>, size: usize) -> QvResult<&'a [u8]> {
    let s = section.ok_or(MALFORMED)?;
    if s.len() == size {
        Ok(s)
    } else {
        Err(MALFORMED)
    }
}

impl<'a> Portrait<'a> {
    /// Validates untrusted bytes completely. After `Ok`, no accessor can fail on them.
    /// `bytes` must start on a `SECTION_ALIGNMENT` boundary and be exactly the portrait.
    pub fn open(bytes: &'a [u8]) -> QvResult<Self> {
        Self::parse(bytes, Depth::Full)
    }

    /// Rebuilds the view of bytes `open` accepted earlier, checking only the layout.
    /// Safe on any bytes (it never reads out of bounds) but, unlike `open`, it does not
    /// prove the contents consistent; the player's reads stay bounds-checked regardless.
    pub fn reopen(bytes: &'a [u8]) -> QvResult<Self> {
        Self::parse(bytes, Depth::Layout)
    }

    /// Length of the portrait that starts at `bytes`, read from its header
    /// (for callers that hold only the start of an already validated portrait).
    pub fn stated_size(head: &[u8]) -> QvResult<u64> {
        u64_at(head, header::TOTAL_SIZE)
    }

    fn parse(bytes: &'a [u8], depth: Depth) -> QvResult<Self> {
        check_header(bytes, depth)?;
        let sections = read_section_table(bytes)?;
        let meta_bytes = sections.meta.ok_or(MALFORMED)?;
        let m = read_meta(meta_bytes)?;
        let portrait = Self::layout(bytes, &sections, m)?;
        if depth == Depth::Full {
            portrait.check_contents()?;
        }
        Ok(portrait)
    }

    fn layout(bytes: &'a [u8], s: &Sections<'a>, m: Meta) -> QvResult<Self> {
        let v = m.vertex_count as u64;
        let r = m.reduced_dim as u64;
        let k = m.force_count as u64;
        let e = m.excitation_count as u64;
        let n = m.irf_count as u64;
        let samples = m.sample_count as u64;
        let value = m.encoding.value_size() as u64;
        let rec = RECORD_SIZE as u64;

        let rest = f32s(exact(s.rest, product(&[v, 3, 4])?)?)?;
        let basis = f32s(exact(s.basis, product(&[v, r, 3, 4])?)?)?;
        let force_table = product(&[k, rec])?;
        let forces_bytes = exact(s.forces, force_table + product(&[k, r, 4])?)?;
        let (force_records, force_rest) = forces_bytes.split_at(force_table);
        let excitations = u32s(exact(s.excitations, product(&[e, rec])?)?)?;
        let irfs = u32s(exact(s.irfs, product(&[n, rec])?)?)?;
        let starts = f32s(exact(s.starts, product(&[n, 2, r, 4])?)?)?;
        let traj_size = product(&[samples, r, value])?;
        let samples_view = |b: &'a [u8]| -> QvResult<Samples<'a>> {
            Ok(match m.encoding {
                Encoding::F32 => Samples::F32(f32s(b)?),
                Encoding::F16 | Encoding::Fixed16 => Samples::Half(u16s(b)?),
            })
        };
        let trajectory = samples_view(exact(s.trajectory, traj_size)?)?;
        let velocities = match s.velocities {
            Some(_) if !cfg!(feature = "velocities") => {
                return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE)
            }
            Some(_) => Some(samples_view(exact(s.velocities, traj_size)?)?),
            None => None,
        };
        let scales = match (m.encoding, s.scales) {
            (Encoding::Fixed16, scales) => f32s(exact(scales, product(&[n, 2, r, 4])?)?)?,
            (_, None) => &[],
            (_, Some(_)) => return Err(MALFORMED),
        };
        let names = match s.names {
            Some(names) if names.len() < product(&[e + 1, 4])? => return Err(MALFORMED),
            names => names,
        };
        // Sections only a renderer needs: a build without their feature skips them.
        let triangles = match s.triangles {
            Some(b) if cfg!(feature = "normals") => Some(Triangles::layout(b, m.vertex_count)?),
            _ => None,
        };
        let bounds = match s.bounds {
            Some(b) if cfg!(feature = "bounds") => Some(Bounds::layout(b, m.reduced_dim, m.force_count, m.irf_count)?),
            _ => None,
        };
        let normal_basis = match s.normal_basis {
            Some(b) if cfg!(feature = "normals") => {
                let floats = f32s(exact(Some(b), product(&[v, r + 1, 3, 4])?)?)?;
                Some(floats.split_at(3 * v as usize))
            }
            _ => None,
        };
        Ok(Self {
            bytes,
            meta: m,
            rest,
            basis,
            forces: u32s(force_records)?,
            force_rest: f32s(force_rest)?,
            excitations,
            irfs,
            starts,
            trajectory,
            velocities,
            scales,
            names,
            triangles,
            bounds,
            normal_basis,
        })
    }

    /// Every count, index and float; called once by `open`.
    fn check_contents(&self) -> QvResult<()> {
        let m = &self.meta;
        let finite_all = |values: &[f32]| -> QvResult<()> { values.iter().try_for_each(|&x| plausible(x)) };
        finite_all(self.rest)?;
        finite_all(self.basis)?;
        finite_all(self.force_rest)?;
        finite_all(self.starts)?;
        finite_all(self.scales)?;
        if m.encoding == Encoding::Fixed16 {
            // Largest decoded value is 32768 × scale.
            self.scales.iter().try_for_each(|&s| plausible(s * 32768.0))?;
        }
        check_samples(self.trajectory, m.encoding)?;
        if let Some(vel) = self.velocities {
            check_samples(vel, m.encoding)?;
        }
        let n = m.irf_count;
        let in_range = |first: u32, count: u32, limit: u32| first.checked_add(count).is_some_and(|end| end <= limit);
        for j in 0..n {
            let irf = self.irf(j).ok_or(MALFORMED)?;
            let reserved = record(self.irfs, j).ok_or(MALFORMED)?[3];
            if irf.sample_count < 2
                || !in_range(irf.sample_first, irf.sample_count, m.sample_count)
                || irf.entry >= m.excitation_count + m.force_count
                || reserved != 0
            {
                return Err(MALFORMED);
            }
        }
        for x in 0..m.excitation_count {
            let ex = self.excitation(x).ok_or(MALFORMED)?;
            let duration = self.excitation_duration_s(x).ok_or(MALFORMED)?;
            if ex.force >= m.force_count || ex.irf_count == 0 || !in_range(ex.irf_first, ex.irf_count, n) {
                return Err(MALFORMED);
            }
            if !(duration.is_finite() && duration >= 0.0) {
                return Err(Status::QV_ERROR_NOT_FINITE);
            }
            self.check_entry(ex.irf_first, ex.irf_count, x)?;
        }
        for k in 0..m.force_count {
            let (first, count) = self.continuations(k).ok_or(MALFORMED)?;
            let [_, _, reserved_a, reserved_b] = record(self.forces, k).ok_or(MALFORMED)?;
            if !in_range(first, count, n) || reserved_a != 0 || reserved_b != 0 {
                return Err(MALFORMED);
            }
            self.check_entry(first, count, m.excitation_count + k)?;
        }
        if self.names.is_some() {
            self.check_names()?;
        }
        if let Some(t) = self.triangles {
            t.check()?;
        }
        if let Some(b) = self.bounds {
            b.check()?;
        }
        if let Some((rest, derivatives)) = self.normal_basis {
            finite_all(rest)?;
            finite_all(derivatives)?;
        }
        Ok(())
    }

    /// Every IRF in `[first, first + count)` must belong to palette entry `entry`.
    fn check_entry(&self, first: u32, count: u32, entry: u32) -> QvResult<()> {
        (first..first + count).try_for_each(|j| match self.irf(j) {
            Some(irf) if irf.entry == entry => Ok(()),
            _ => Err(MALFORMED),
        })
    }

    fn check_names(&self) -> QvResult<()> {
        let e = self.meta.excitation_count;
        let mut previous = 0;
        for x in 0..e {
            let name = self.name_bytes(x).ok_or(MALFORMED)?;
            let start = self.name_offset(x).ok_or(MALFORMED)?;
            if start != previous || name.is_empty() || name.contains(&0) || core::str::from_utf8(name).is_err() {
                return Err(MALFORMED);
            }
            previous = start + name.len();
        }
        Ok(())
    }

    pub fn meta(&self) -> &Meta {
        &self.meta
    }

    /// The whole blob, as given to `open`.
    pub fn bytes(&self) -> &'a [u8] {
        self.bytes
    }

    pub fn reduced_dim(&self) -> usize {
        self.meta.reduced_dim as usize
    }

    /// Rest positions, xyz per vertex.
    pub fn rest_positions(&self) -> &'a [f32] {
        self.rest
    }

    /// Basis rows of `count` vertices from `first`: [vertex][mode][xyz].
    pub fn basis_rows(&self, first: usize, count: usize) -> Option<&'a [f32]> {
        let row = self.reduced_dim().checked_mul(3)?;
        let start = first.checked_mul(row)?;
        let end = first.checked_add(count)?.checked_mul(row)?;
        self.basis.get(start..end)
    }

    /// The whole basis, [vertex][mode][xyz] (for GPU upload).
    pub fn basis(&self) -> &'a [f32] {
        self.basis
    }

    pub fn excitation(&self, index: u32) -> Option<Excitation> {
        let [force, irf_first, irf_count, _] = record(self.excitations, index)?;
        Some(Excitation { force, irf_first, irf_count })
    }

    /// The designer's duration T_e of an excitation, in seconds.
    pub fn excitation_duration_s(&self, index: u32) -> Option<f32> {
        record(self.excitations, index).map(|rec| f32::from_bits(rec[3]))
    }

    /// Continuation IRFs of force k: (first, count).
    pub fn continuations(&self, force: u32) -> Option<(u32, u32)> {
        let [first, count, _, _] = record(self.forces, force)?;
        Some((first, count))
    }

    /// Reduced rest state q of force k (its velocity is zero).
    pub fn force_rest(&self, force: u32) -> Option<&'a [f32]> {
        let r = self.reduced_dim();
        let start = (force as usize).checked_mul(r)?;
        self.force_rest.get(start..start.checked_add(r)?)
    }

    pub fn irf(&self, index: u32) -> Option<Irf> {
        let [sample_first, sample_count, entry, _] = record(self.irfs, index)?;
        Some(Irf { sample_first, sample_count, entry })
    }

    /// Start states of IRFs [first, first + count): (q, q̇) per IRF, 2r floats each.
    pub fn start_states(&self, first: u32, count: u32) -> Option<&'a [f32]> {
        let width = 2 * self.reduced_dim();
        let start = (first as usize).checked_mul(width)?;
        let end = (first as usize).checked_add(count as usize)?.checked_mul(width)?;
        self.starts.get(start..end)
    }

    /// True when the portrait stores velocity samples (cubic Hermite playback).
    pub fn has_velocities(&self) -> bool {
        self.velocities.is_some()
    }

    /// Writes sample `s` of IRF `j`'s q (or q̇, when `velocity`) into `out[..r]`.
    /// Returns false when the portrait has no such sample (or no velocities).
    pub fn sample(&self, j: u32, s: u32, velocity: bool, out: &mut [f32]) -> bool {
        let r = self.reduced_dim();
        let Some(irf) = self.irf(j) else { return false };
        if s >= irf.sample_count {
            return false;
        }
        let samples = if velocity { self.velocities } else { Some(self.trajectory) };
        let Some(samples) = samples else { return false };
        let Some(out) = out.get_mut(..r) else { return false };
        let Some(row) = (irf.sample_first as usize).checked_add(s as usize).and_then(|i| i.checked_mul(r)) else {
            return false;
        };
        let Some(end) = row.checked_add(r) else { return false };
        match samples {
            Samples::F32(values) => match values.get(row..end) {
                Some(src) => out.copy_from_slice(src),
                None => return false,
            },
            Samples::Half(raw) => {
                let Some(src) = raw.get(row..end) else { return false };
                match self.meta.encoding {
                    Encoding::F16 => out.iter_mut().zip(src).for_each(|(o, &h)| *o = f16_to_f32(h)),
                    _ => {
                        let Some(scale) = self.scale_row(j, velocity) else { return false };
                        for ((o, &h), &sc) in out.iter_mut().zip(src).zip(scale) {
                            *o = (h as i16) as f32 * sc;
                        }
                    }
                }
            }
        }
        true
    }

    /// Coordinate `k` of sample `s` of IRF `j`'s q, decoded as `sample` decodes it.
    pub fn sample_value(&self, j: u32, s: u32, k: usize) -> Option<f32> {
        let r = self.reduced_dim();
        let irf = self.irf(j)?;
        if s >= irf.sample_count || k >= r {
            return None;
        }
        let at = (irf.sample_first as usize).checked_add(s as usize)?.checked_mul(r)?.checked_add(k)?;
        match self.trajectory {
            Samples::F32(values) => values.get(at).copied(),
            Samples::Half(raw) => {
                let h = *raw.get(at)?;
                match self.meta.encoding {
                    Encoding::F16 => Some(f16_to_f32(h)),
                    _ => Some((h as i16) as f32 * *self.scale_row(j, false)?.get(k)?),
                }
            }
        }
    }

    /// Render triangles and adjacency (`TRIS`), when stored and built with `normals`.
    pub fn triangles(&self) -> Option<Triangles<'a>> {
        self.triangles
    }

    /// The linear normal basis (`NBAS`): raw rest normals [V][3] and their derivatives
    /// per mode [V][r][3], when stored and built with `normals`.
    pub fn normal_basis(&self) -> Option<(&'a [f32], &'a [f32])> {
        self.normal_basis
    }

    /// Bake-time extents (`BNDS`), when stored and built with `bounds`.
    pub fn bounds(&self) -> Option<Bounds<'a>> {
        self.bounds
    }

    fn scale_row(&self, j: u32, velocity: bool) -> Option<&'a [f32]> {
        let r = self.reduced_dim();
        let base = (j as usize).checked_mul(2 * r)?.checked_add(if velocity { r } else { 0 })?;
        self.scales.get(base..base.checked_add(r)?)
    }

    /// Name of excitation `index`, if the portrait stores names.
    pub fn name(&self, index: u32) -> Option<&'a str> {
        core::str::from_utf8(self.name_bytes(index)?).ok()
    }

    /// Index of the excitation called `name`. `Err(MISSING_SECTION)` without names.
    pub fn find_excitation(&self, name: &[u8]) -> QvResult<u32> {
        if !cfg!(feature = "names") {
            return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
        }
        if self.names.is_none() {
            return Err(Status::QV_ERROR_MISSING_SECTION);
        }
        (0..self.meta.excitation_count)
            .find(|&x| self.name_bytes(x) == Some(name))
            .ok_or(Status::QV_ERROR_NOT_FOUND)
    }

    fn name_offset(&self, index: u32) -> Option<usize> {
        let names = self.names?;
        u32_at(names, (index as usize).checked_mul(4)?).ok().map(|o| o as usize)
    }

    fn name_bytes(&self, index: u32) -> Option<&'a [u8]> {
        let names = self.names?;
        let table = (self.meta.excitation_count as usize + 1) * 4;
        let start = self.name_offset(index)?;
        let end = u32_at(names, (index as usize).checked_add(1)?.checked_mul(4)?).ok()? as usize;
        names.get(table..)?.get(start..end)
    }
}

/// Record `index` of a table of four-u32 records.
fn record(table: &[u32], index: u32) -> Option<[u32; 4]> {
    let start = (index as usize).checked_mul(4)?;
    match table.get(start..start.checked_add(4)?)? {
        &[a, b, c, d] => Some([a, b, c, d]),
        _ => None,
    }
}

/// A stored float: finite (else NOT_FINITE) and at most `MAX_STORED_MAGNITUDE` (else
/// MALFORMED).
pub(crate) fn plausible(x: f32) -> QvResult<()> {
    if !x.is_finite() {
        Err(Status::QV_ERROR_NOT_FINITE)
    } else if x.abs() > MAX_STORED_MAGNITUDE {
        Err(MALFORMED)
    } else {
        Ok(())
    }
}

fn check_samples(samples: Samples<'_>, encoding: Encoding) -> QvResult<()> {
    match (samples, encoding) {
        (Samples::F32(values), _) => values.iter().try_for_each(|&x| plausible(x)),
        (Samples::Half(raw), Encoding::F16) => raw.iter().try_for_each(|&h| plausible(f16_to_f32(h))),
        (Samples::Half(_), _) => Ok(()), // fixed16 is finite by construction; scales are checked
    }
}

fn check_header(bytes: &[u8], depth: Depth) -> QvResult<()> {
    if (bytes.as_ptr() as usize) % format::SECTION_ALIGNMENT != 0 {
        return Err(Status::QV_ERROR_MISALIGNED);
    }
    let magic_len = format::MAGIC.len().min(bytes.len());
    if bytes.get(..magic_len) != format::MAGIC.get(..magic_len) {
        return Err(Status::QV_ERROR_BAD_MAGIC);
    }
    if bytes.len() < format::HEADER_SIZE {
        return Err(Status::QV_ERROR_TRUNCATED);
    }
    if u16_at(bytes, header::MAJOR)? != format::VERSION_MAJOR {
        return Err(Status::QV_ERROR_UNSUPPORTED_VERSION);
    }
    let total = u64_at(bytes, header::TOTAL_SIZE)?;
    if (bytes.len() as u64) < total {
        return Err(Status::QV_ERROR_TRUNCATED);
    }
    if (bytes.len() as u64) > total || u32_at(bytes, header::CHECKSUM_ALGORITHM)? != format::CHECKSUM_CRC32C {
        return Err(MALFORMED);
    }
    if depth == Depth::Full {
        if format::portrait_checksum(bytes).ok_or(MALFORMED)? != u32_at(bytes, header::CHECKSUM)? {
            return Err(Status::QV_ERROR_CHECKSUM);
        }
    }
    let header_size = u32_at(bytes, header::HEADER_SIZE)? as usize;
    if header_size < format::HEADER_SIZE
        || header_size % format::SECTION_ALIGNMENT != 0
        || u32_at(bytes, header::FLAGS)? != 0
    {
        return Err(MALFORMED);
    }
    Ok(())
}

fn read_section_table(bytes: &[u8]) -> QvResult<Sections<'_>> {
    let header_size = u32_at(bytes, header::HEADER_SIZE)? as u64;
    let count = u32_at(bytes, header::SECTION_COUNT)?;
    let table = u64_at(bytes, header::SECTION_TABLE_OFFSET)?;
    if count > format::MAX_SECTIONS || table < header_size || table % format::SECTION_ALIGNMENT as u64 != 0 {
        return Err(MALFORMED);
    }
    let table = to_usize(table)?;
    let table_end = table.checked_add(count as usize * format::SECTION_ENTRY_SIZE).ok_or(MALFORMED)?;
    if table_end > bytes.len() {
        return Err(MALFORMED);
    }
    let mut s = Sections::default();
    let mut previous_end = table_end;
    for i in 0..count as usize {
        let at = table + i * format::SECTION_ENTRY_SIZE;
        let tag_value = u32_at(bytes, at)?;
        let flags = u32_at(bytes, at + 4)?;
        let offset = to_usize(u64_at(bytes, at + 8)?)?;
        let size = to_usize(u64_at(bytes, at + 16)?)?;
        let reserved = u64_at(bytes, at + 24)?;
        let end = offset.checked_add(size).ok_or(MALFORMED)?;
        if flags & !format::FLAG_REQUIRED != 0
            || reserved != 0
            || offset % format::SECTION_ALIGNMENT != 0
            || offset < previous_end
            || end > bytes.len()
        {
            return Err(MALFORMED);
        }
        previous_end = end;
        let body = bytes.get(offset..end).ok_or(MALFORMED)?;
        let slot = match tag_value {
            tag::META => &mut s.meta,
            tag::REST => &mut s.rest,
            tag::BASIS => &mut s.basis,
            tag::FORCES => &mut s.forces,
            tag::EXCITATIONS => &mut s.excitations,
            tag::IRFS => &mut s.irfs,
            tag::STARTS => &mut s.starts,
            tag::TRAJECTORY => &mut s.trajectory,
            tag::VELOCITIES => &mut s.velocities,
            tag::SCALES => &mut s.scales,
            tag::NAMES => &mut s.names,
            tag::TRIANGLES => &mut s.triangles,
            tag::BOUNDS => &mut s.bounds,
            tag::NORMAL_BASIS => &mut s.normal_basis,
            _ if flags & format::FLAG_REQUIRED != 0 => return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE),
            _ => continue, // unknown optional section: skipped
        };
        if slot.replace(body).is_some() {
            return Err(MALFORMED); // each tag at most once
        }
    }
    Ok(s)
}

fn read_meta(b: &[u8]) -> QvResult<Meta> {
    if b.len() < meta::SIZE {
        return Err(MALFORMED);
    }
    let u = |at| u32_at(b, at);
    let f = |at| f32_at(b, at);
    let encoding = Encoding::from_u32(u(meta::ENCODING)?).ok_or(MALFORMED)?;
    if encoding != Encoding::F32 && !cfg!(feature = "quantized") {
        return Err(Status::QV_ERROR_UNSUPPORTED_FEATURE);
    }
    let m = Meta {
        vertex_count: u(meta::VERTEX_COUNT)?,
        reduced_dim: u(meta::REDUCED_DIM)?,
        excitation_count: u(meta::EXCITATION_COUNT)?,
        force_count: u(meta::FORCE_COUNT)?,
        irf_count: u(meta::IRF_COUNT)?,
        sample_count: u(meta::SAMPLE_COUNT)?,
        sample_dt_s: f(meta::SAMPLE_DT_S)?,
        tau_c_s: f(meta::TAU_C_S)?,
        lambda_per_s: f(meta::LAMBDA_PER_S)?,
        rest_tolerance: f(meta::REST_TOLERANCE)?,
        encoding,
    };
    let counts_ok = (1..=limits::MAX_VERTICES).contains(&m.vertex_count)
        && (1..=limits::MAX_REDUCED_DIM).contains(&m.reduced_dim)
        && (1..=limits::MAX_ENTRIES).contains(&m.excitation_count)
        && (1..=limits::MAX_ENTRIES).contains(&m.force_count)
        && (1..=limits::MAX_IRFS).contains(&m.irf_count)
        && m.sample_count <= u32::MAX / limits::MAX_REDUCED_DIM;
    if !counts_ok {
        return Err(MALFORMED);
    }
    let scalars = [m.sample_dt_s, m.tau_c_s, m.lambda_per_s, m.rest_tolerance];
    if scalars.iter().any(|x| !x.is_finite()) {
        return Err(Status::QV_ERROR_NOT_FINITE);
    }
    // τ_c ≤ 1e3 s and λ ≤ 1e6 /s keep τ_c²|Δq̇|² and e^(−λτ) well inside f32.
    if !(m.sample_dt_s > 0.0) || !(0.0..=1.0e3).contains(&m.tau_c_s) || !(0.0..=1.0e6).contains(&m.lambda_per_s) || m.rest_tolerance < 0.0 {
        return Err(MALFORMED);
    }
    Ok(m)
}
