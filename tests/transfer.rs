//! Radiance transfer (`XFER`) through the player: the same numbers as the baker's own
//! evaluation of the stored basis and map at every state played, the rest transfer
//! exactly at rest, AO alone equal to the AO channel, and every bad call refused with
//! the output untouched.

use quaver::sections::transfer;
use quaver::transfer::Channels;
use quaver::{Player, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, PackOptions};
use quaver_bake::synthetic::{synthetic, SyntheticSpec};
use quaver_bake::transfer::TransferData;

fn portrait(options: &PackOptions) -> (AlignedBytes, TransferData) {
    let (data, _) = synthetic(&SyntheticSpec::default());
    let stored = data.transfer.clone().expect("synthetic transfer");
    (AlignedBytes::new(&pack::write(&data, options).unwrap()), stored)
}

fn with_transfer() -> PackOptions {
    PackOptions::default().with(transfer::TAG)
}

#[test]
fn the_player_evaluates_what_the_baker_stored_at_every_state_it_plays() {
    let (bytes, stored) = portrait(&with_transfer());
    let p = Portrait::open(&bytes).unwrap();
    let n = p.meta().vertex_count;
    let mut buffer = vec![0.0f32; Player::buffer_len(&p)];
    let mut player = Player::new(p, &mut buffer).unwrap();
    let (mut all, mut ao) = (vec![0.0f32; 4 * n as usize], vec![0.0f32; n as usize]);
    let mut worst = 0.0f32;
    for frame in 0..240 {
        if frame % 37 == 0 {
            player.excite((frame / 37) % p.meta().excitation_count).unwrap();
        }
        player.advance(1.0 / 60.0).unwrap();
        player.transfer(0, n, Channels::All, &mut all).unwrap();
        player.transfer(0, n, Channels::AmbientOcclusion, &mut ao).unwrap();
        let want = stored.evaluate(player.reduced_state());
        // f32 sums of at most a few dozen terms of size ≤ 1 against the f64 reference.
        worst = all.iter().zip(&want).fold(worst, |m, (a, b)| m.max((a - b).abs()));
        assert!(all.iter().step_by(4).zip(&ao).all(|(a, b)| a == b), "frame {frame}: AO alone differs from the AO channel");
        assert!(all.chunks_exact(4).all(|c| (0.0..=1.0).contains(&c[0])), "frame {frame}: AO outside [0, 1]");
        assert!(all.chunks_exact(4).all(|c| (c[1] * c[1] + c[2] * c[2] + c[3] * c[3] - 1.0).abs() < 1e-5), "frame {frame}: bent normal not unit");
    }
    assert!(worst < 1e-4, "player against the baker's evaluation: {worst}");
}

#[test]
fn at_rest_the_player_returns_the_rest_transfer() {
    let (bytes, stored) = portrait(&with_transfer());
    let p = Portrait::open(&bytes).unwrap();
    let n = p.meta().vertex_count as usize;
    let mut buffer = vec![0.0f32; Player::buffer_len(&p)];
    let player = Player::new(p, &mut buffer).unwrap();
    assert!(player.is_at_rest());
    let mut out = vec![0.0f32; 4 * n];
    player.transfer(0, n as u32, Channels::All, &mut out).unwrap();
    let mut c = vec![1.0f32; 2];
    player.transfer_coordinates(&mut c).unwrap();
    assert_eq!(c, [0.0, 0.0], "coordinates at the expansion point");
    for v in 0..n {
        assert_eq!(out[4 * v], stored.rest[v].clamp(0.0, 1.0), "AO of vertex {v}");
        let b: Vec<f32> = (1..4).map(|k| stored.rest[k * n + v]).collect();
        let len = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        for k in 0..3 {
            assert!((out[4 * v + 1 + k] - b[k] / len).abs() < 1e-6, "bent normal of vertex {v}");
        }
    }
}

#[test]
fn bad_calls_are_refused_and_leave_the_output_alone() {
    let (bytes, _) = portrait(&with_transfer());
    let p = Portrait::open(&bytes).unwrap();
    let n = p.meta().vertex_count;
    let mut buffer = vec![0.0f32; Player::buffer_len(&p)];
    let player = Player::new(p, &mut buffer).unwrap();
    let mut out = vec![7.0f32; 4 * n as usize];
    assert_eq!(player.transfer(n - 1, 2, Channels::All, &mut out), Err(Status::QV_ERROR_OUT_OF_RANGE));
    assert_eq!(player.transfer(u32::MAX, 2, Channels::All, &mut out), Err(Status::QV_ERROR_OUT_OF_RANGE));
    assert_eq!(player.transfer(0, n, Channels::All, &mut out[..4 * n as usize - 1]), Err(Status::QV_ERROR_BUFFER_TOO_SMALL));
    assert_eq!(player.transfer(0, n, Channels::AmbientOcclusion, &mut out[..n as usize - 1]), Err(Status::QV_ERROR_BUFFER_TOO_SMALL));
    assert_eq!(player.transfer_coordinates(&mut out[..1]), Err(Status::QV_ERROR_BUFFER_TOO_SMALL));
    assert!(out.iter().all(|&x| x == 7.0), "output written on error");
    // A sub-range is the matching slice of the whole.
    let mut whole = vec![0.0f32; 4 * n as usize];
    player.transfer(0, n, Channels::All, &mut whole).unwrap();
    player.transfer(5, 9, Channels::All, &mut out).unwrap();
    assert_eq!(&out[..36], &whole[20..56]);
}

#[test]
fn a_portrait_without_transfer_says_so() {
    let (bytes, _) = portrait(&PackOptions::default());
    let p = Portrait::open(&bytes).unwrap();
    assert!(p.transfer().is_none());
    let mut buffer = vec![0.0f32; Player::buffer_len(&p)];
    let player = Player::new(p, &mut buffer).unwrap();
    let mut out = vec![0.0f32; 4];
    assert_eq!(player.transfer(0, 1, Channels::All, &mut out), Err(Status::QV_ERROR_MISSING_SECTION));
    assert_eq!(player.transfer_coordinates(&mut out), Err(Status::QV_ERROR_MISSING_SECTION));
}
