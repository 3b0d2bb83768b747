//! `qv_player_hit`: a game's contact (a point and an impulse) plays the excitation that
//! lands there along that direction: at its own strength what `excite` plays, between
//! baked strengths what `excite_scaled` plays, between two directions with baked mix
//! levels what `excite_mix` plays, each bit for bit; a contact no excitation reaches
//! changes nothing.

use quaver::hit::{choose, Choice, REACH};
use quaver::{Player, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, PackOptions};
use quaver_bake::synthetic::{synthetic, SyntheticSpec};

/// Three excitations (landing along +x, +y, +z around (0.1 e, 0, 0), radius 0.25, 2 N·s),
/// excitation 0 also baked at strengths 0.5 and 2, and mixed with excitation 2 at 0.5.
fn portrait_bytes(options: &PackOptions) -> AlignedBytes {
    let spec = SyntheticSpec {
        vertices: 12,
        reduced_dim: 3,
        excitations: 3,
        irfs_per_excitation: 3,
        samples: 8,
        strengths: &[0.5, 2.0],
        mixes: &[0.5],
        ..Default::default()
    };
    AlignedBytes::new(&pack::write(&synthetic(&spec).0, options).unwrap())
}

/// Plays 40 frames on two players and asserts the same bits every frame.
fn same_motion(a: &mut Player<'_, '_>, b: &mut Player<'_, '_>) {
    for _ in 0..40 {
        a.advance(1.0 / 60.0).unwrap();
        b.advance(1.0 / 60.0).unwrap();
        let bits = |p: &Player<'_, '_>| p.reduced_state().iter().chain(p.reduced_velocity()).map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(a), bits(b));
    }
}

fn players<'p, 'b>(p: Portrait<'p>, buffers: &'b mut [Vec<f32>; 2], first: impl Fn(&mut Player<'_, '_>)) -> (Player<'p, 'b>, Player<'p, 'b>) {
    let [x, y] = buffers;
    let (mut a, mut b) = (Player::new(p, x).unwrap(), Player::new(p, y).unwrap());
    // Both already moving, so the lookups have a state to match.
    first(&mut a);
    first(&mut b);
    (a, b)
}

#[test]
fn each_kind_of_hit_plays_the_call_it_stands_for_bit_for_bit() {
    let bytes = portrait_bytes(&PackOptions::all());
    let p = Portrait::open(&bytes).unwrap();
    let len = Player::buffer_len(&p);
    let warm = |pl: &mut Player<'_, '_>| {
        pl.excite(1).unwrap();
        pl.advance(0.05).unwrap();
    };
    for e in 0..3u32 {
        let l = p.landing(e).unwrap();
        let impulse = l.direction.map(|d| d * l.momentum_n_s);
        let mut buffers = [vec![0.0; len], vec![0.0; len]];
        let (mut a, mut b) = players(p, &mut buffers, warm);
        let chosen = a.hit(l.center, impulse).unwrap();
        assert_eq!(chosen.choice, Choice::Excite { excitation: e, strength: 1.0 }, "excitation {e}");
        b.excite(e).unwrap();
        same_motion(&mut a, &mut b);
    }
    // Between the baked strengths 1 and 2 of excitation 0: excite_scaled at 1.5.
    let l = p.landing(0).unwrap();
    let mut buffers = [vec![0.0; len], vec![0.0; len]];
    let (mut a, mut b) = players(p, &mut buffers, warm);
    let chosen = a.hit(l.center, l.direction.map(|d| d * l.momentum_n_s * 1.5)).unwrap();
    let Choice::Scaled { excitation: 0, strength } = chosen.choice else { panic!("{chosen:?}") };
    assert!((strength - 1.5).abs() < 1e-6, "{strength}");
    b.excite_scaled(0, strength).unwrap();
    same_motion(&mut a, &mut b);
    // Half way between excitation 0 (+x) and 2 (+z), which have a baked mix level, at a
    // point both reach: excite_mix at the weight along the impulse.
    let (l0, l2) = (p.landing(0).unwrap(), p.landing(2).unwrap());
    let between = [0.1, 0.0, 0.0];
    let mut buffers = [vec![0.0; len], vec![0.0; len]];
    let (mut a, mut b) = players(p, &mut buffers, warm);
    let impulse = [l0.momentum_n_s * 0.7, 0.0, l2.momentum_n_s * 0.3];
    let chosen = a.hit(between, impulse).unwrap();
    let Choice::Mix { a: 0, b: 2, weight } = chosen.choice else { panic!("{chosen:?}") };
    assert!((weight - 0.3).abs() < 1e-5, "{weight}");
    b.excite_mix(0, 2, weight).unwrap();
    same_motion(&mut a, &mut b);
}

#[test]
fn a_hit_nothing_reaches_changes_nothing() {
    let bytes = portrait_bytes(&PackOptions::all());
    let p = Portrait::open(&bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    player.excite(1).unwrap();
    player.advance(0.1).unwrap();
    let snapshot = |pl: &Player<'_, '_>| (pl.state(), pl.reduced_state().to_vec());
    let before = snapshot(&player);
    let l = p.landing(0).unwrap();
    // Beyond REACH radii of every landing.
    let far = [l.center[0] + 10.0 * REACH * l.radius_m, 0.0, 0.0];
    assert_eq!(player.hit(far, [2.0, 0.0, 0.0]), Err(Status::QV_ERROR_NOT_FOUND));
    // Against every direction (−x −y −z is more than 60° from each axis).
    assert_eq!(player.hit(l.center, [-1.0, -1.0, -1.0]), Err(Status::QV_ERROR_NOT_FOUND));
    assert_eq!(player.hit([f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0]), Err(Status::QV_ERROR_NOT_FINITE));
    assert_eq!(player.hit(l.center, [0.0; 3]), Err(Status::QV_ERROR_OUT_OF_RANGE));
    assert!(snapshot(&player) == before, "a refused hit changed the player");
    // A portrait without HITS says so.
    let bare = portrait_bytes(&PackOptions::all().without(quaver::sections::hits::TAG));
    let bare = Portrait::open(&bare).unwrap();
    assert_eq!(choose(&bare, l.center, [1.0, 0.0, 0.0]), Err(Status::QV_ERROR_MISSING_SECTION));
}
