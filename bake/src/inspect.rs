//! `quaver inspect`: what a portrait holds and what each section costs.

use std::fmt::Write;

use quaver::{sections, Portrait};

use crate::pack::section_table;

/// A human-readable summary of an opened portrait.
pub fn describe(portrait: &Portrait<'_>) -> String {
    let m = portrait.meta();
    let bytes = portrait.bytes();
    let mut out = String::new();
    let total = bytes.len() as f64;
    let _ =
        writeln!(out, "portrait: {} bytes, format v{}.{}", bytes.len(), u16::from_le_bytes([bytes[8], bytes[9]]), u16::from_le_bytes([bytes[10], bytes[11]]));
    let _ = writeln!(
        out,
        "vertices {}  r {}  excitations {}  forces {}  IRFs {}  samples {}",
        m.vertex_count, m.reduced_dim, m.excitation_count, m.force_count, m.irf_count, m.sample_count
    );
    let _ = writeln!(
        out,
        "sample dt {:.5} s  tau_c {:.4} s  lambda {:.3} /s  rest tolerance {:.3e}  encoding {:?}  velocities {}",
        m.sample_dt_s,
        m.tau_c_s,
        m.lambda_per_s,
        m.rest_tolerance,
        m.encoding,
        if portrait.has_velocities() { "yes" } else { "no" }
    );
    let covered_s = m.sample_count.saturating_sub(m.irf_count) as f64 * m.sample_dt_s as f64;
    let _ = writeln!(out, "covered motion {:.1} s ({:.0} bytes per second)", covered_s, total / covered_s.max(1e-9));
    let _ = writeln!(out, "{:<6} {:>9} {:>6} {:>12} {:>7}  read by this player", "tag", "required", "since", "bytes", "share");
    for (tag, flags, _, size) in section_table(bytes) {
        let required = if flags & quaver::format::FLAG_REQUIRED != 0 { "yes" } else { "no" };
        let known = tag.as_bytes().try_into().ok().and_then(|b: [u8; 4]| sections::info(u32::from_le_bytes(b)));
        let (since, read) = match known {
            Some(info) => (format!("1.{}", info.minor), if info.built { "yes" } else { "no (feature off)" }),
            None => ("?".to_string(), "no (unknown section)"),
        };
        let _ = writeln!(out, "{:<6} {:>9} {:>6} {:>12} {:>6.1}%  {read}", tag, required, since, size, 100.0 * size as f64 / total);
    }
    let _ = writeln!(out, "excitations:");
    for x in 0..m.excitation_count {
        let ex = portrait.excitation(x).expect("validated");
        let name = portrait.name(x).unwrap_or("(unnamed)");
        let (family, strength) = portrait.strength_of(x).expect("validated");
        let (lo, hi) = portrait.strength_range(x).expect("validated");
        let strength = match (family == x, lo < hi) {
            (_, false) => String::new(),
            (true, true) => format!("  strength {strength} of [{lo}, {hi}]"),
            (false, true) => format!("  strength {strength} of excitation {family}"),
        };
        let mix = portrait.mix_of(x).map_or(String::new(), |(a, b, w)| format!("  mix {w} of {b} into {a}"));
        let _ = writeln!(out, "  {x:>3} {name:<20} force {}  IRFs {}{strength}{mix}", ex.force, ex.irf_count);
    }
    for k in 0..m.force_count {
        let (_, count) = portrait.continuations(k).expect("validated");
        let _ = writeln!(out, "  force {k}: {count} continuation IRFs");
    }
    if let Some(t) = portrait.transfer() {
        let what = if t.channels == 4 { "AO and bent normals" } else { "AO" };
        let map = if t.order == 2 { "quadratic" } else { "linear" };
        let _ = writeln!(out, "transfer: {what} per vertex, r_t = {} modes, {map} map from q ({} terms)", t.rank, t.map.len() / t.rank as usize);
    }
    out
}
