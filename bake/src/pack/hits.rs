//! `HITS`: where each palette entry lands and what it moves, for `qv_player_hit`.

use quaver::sections::hits::Landing;

use super::{f32_bytes, Choice, Context, PackError, Section, Writer};

pub(super) const WRITER: Writer = Writer { tag: quaver::sections::hits::TAG, key: "hits", scene_default: Choice::On, accepts_auto: false, encode };

fn encode(cx: &Context<'_>, _: Choice, _: &[Section]) -> Result<Option<Vec<u8>>, PackError> {
    let Some(landings) = &cx.data.hits else { return Ok(None) };
    if landings.len() != cx.data.excitations.len() {
        return Err(PackError(format!("hits: {} landings for {} excitations", landings.len(), cx.data.excitations.len())));
    }
    let floats: Vec<f32> = landings
        .iter()
        .flat_map(|l| [l.center[0], l.center[1], l.center[2], l.radius_m, l.direction[0], l.direction[1], l.direction[2], l.momentum_n_s])
        .collect();
    Ok(Some(f32_bytes(&floats)))
}

/// Where an impulse field lands: I_v at `positions` (the rest shape). The centroid
/// weighted by |I_v|, the farthest struck vertex from it, the unit total impulse and
/// its size; all zero for a field that strikes nothing.
pub fn landing(positions: &[glam::DVec3], impulse: &[glam::DVec3]) -> Landing {
    let weight: f64 = impulse.iter().map(|i| i.length()).sum();
    if !(weight > 0.0) {
        return Landing { center: [0.0; 3], radius_m: 0.0, direction: [0.0; 3], momentum_n_s: 0.0 };
    }
    let center = positions.iter().zip(impulse).map(|(p, i)| *p * i.length()).sum::<glam::DVec3>() / weight;
    let radius = positions.iter().zip(impulse).filter(|(_, i)| **i != glam::DVec3::ZERO).map(|(p, _)| (*p - center).length()).fold(0.0, f64::max);
    let total: glam::DVec3 = impulse.iter().sum();
    let momentum = total.length();
    let direction = if momentum > 0.0 { (total / momentum).as_vec3().normalize_or_zero().to_array() } else { [0.0; 3] };
    Landing { center: center.as_vec3().to_array(), radius_m: radius as f32, direction, momentum_n_s: if direction == [0.0; 3] { 0.0 } else { momentum as f32 } }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::landing;

    /// Two struck vertices of 1 kg at x = 0 and x = 2 pushed along +y at 3 m/s, one
    /// untouched far away: centroid between them, radius 1, 6 N·s along +y.
    #[test]
    fn a_landing_is_the_struck_vertices_centroid_reach_and_total_impulse() {
        let positions = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0), DVec3::new(50.0, 0.0, 0.0)];
        let impulse = [DVec3::new(0.0, 3.0, 0.0), DVec3::new(0.0, 3.0, 0.0), DVec3::ZERO];
        let l = landing(&positions, &impulse);
        assert_eq!((l.center, l.radius_m, l.direction, l.momentum_n_s), ([1.0, 0.0, 0.0], 1.0, [0.0, 1.0, 0.0], 6.0));
        let none = landing(&positions, &[DVec3::ZERO; 3]);
        assert_eq!((none.radius_m, none.momentum_n_s, none.direction), (0.0, 0.0, [0.0; 3]));
    }
}
