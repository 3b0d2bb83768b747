//! The lookup index (`LKIX`) answers exactly as the scan does: the same IRF on every
//! query, near trajectories, far from everything, on exact ties; the player plays the
//! same motion with and without it; a damaged index is refused, never followed.

use quaver::lookup::{self, Route};
use quaver::sections::lookup_index::{Node, TAG as LKIX};
use quaver::{Player, Portrait, Status};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::pack::{self, seal, section_table, Choice, PackOptions};
use quaver_bake::synthetic::{walk_library, SplitMix, WalkLibrarySpec};

fn library(irfs: usize, r: usize, choice: Choice) -> AlignedBytes {
    let spec = WalkLibrarySpec { irfs, reduced_dim: r, ..Default::default() };
    AlignedBytes::new(&pack::write(&walk_library(&spec).0, &PackOptions::default().choose(LKIX, choice)).unwrap())
}

/// (offset, d²) of the scan over entry 0 of `p`.
fn scan(p: &Portrait<'_>, x: &[f32]) -> Option<(u32, f32)> {
    let (first, count) = p.entry_irfs(0).unwrap();
    lookup::nearest(p.start_states(first, count).unwrap(), x, p.meta().tau_c_s)
}

#[test]
fn the_index_picks_the_scans_irf_on_every_query() {
    let r = 16;
    let bytes = library(16_384, r, Choice::On);
    let p = Portrait::open(&bytes).unwrap();
    assert!(p.lookup_index().is_some_and(|i| i.tree(0).is_some()), "no tree was written");
    let (first, count) = p.entry_irfs(0).unwrap();
    assert_eq!(count, 16_384);
    let mut rng = SplitMix(77);
    let mut sample = vec![0.0f32; r];
    let mut velocity = vec![0.0f32; r];
    let (mut ties, mut tree_answers) = (0, 0);
    for n in 0..100_000u32 {
        let j = first + (rng.next_u64() % count as u64) as u32;
        let irf = p.irf(j).unwrap();
        let x: Vec<f32> = match n % 5 {
            // Along a trajectory (a stored sample) plus a decaying mismatch.
            0 | 1 => {
                let s = (rng.next_u64() % irf.sample_count as u64) as u32;
                assert!(p.sample(j, s, false, &mut sample) && p.sample(j, s, true, &mut velocity));
                let size = rng.range(0.0, 0.05) as f32;
                sample.iter().chain(&velocity).map(|&v| v + size * rng.range(-1.0, 1.0) as f32).collect()
            }
            // Exactly a start state (the rest state starts every walk: exact ties).
            2 => p.start_states(j, 1).unwrap().to_vec(),
            // Far from every start.
            3 => (0..2 * r).map(|_| rng.range(-50.0, 50.0) as f32).collect(),
            // Uniform over the library's range.
            _ => (0..2 * r).map(|k| (rng.range(-1.0, 1.0) / (1 + k % r) as f64) as f32).collect(),
        };
        let want = scan(&p, &x).unwrap();
        let (offset, d, route) = lookup::nearest_in(&p, 0, &x).unwrap();
        assert_eq!((offset, d.to_bits()), (want.0, want.1.to_bits()), "query {n}: the index and the scan differ");
        ties += u32::from(d == 0.0 && offset != (j - first));
        tree_answers += u32::from(route == Route::Tree);
    }
    assert!(ties > 100, "only {ties} queries had an exact tie broken by index");
    assert_eq!(tree_answers, 100_000, "some finite queries fell back to the scan");
}

#[test]
fn the_player_plays_the_same_motion_with_and_without_the_index() {
    let (with, without) = (library(2_000, 8, Choice::On), library(2_000, 8, Choice::Off));
    let (a, b) = (Portrait::open(&with).unwrap(), Portrait::open(&without).unwrap());
    assert!(a.lookup_index().is_some() && b.lookup_index().is_none());
    let (mut buffer_a, mut buffer_b) = (vec![0.0; Player::buffer_len(&a)], vec![0.0; Player::buffer_len(&b)]);
    let (mut pa, mut pb) = (Player::new(a, &mut buffer_a).unwrap(), Player::new(b, &mut buffer_b).unwrap());
    let mut rng = SplitMix(3);
    for step in 0..5_000 {
        if rng.next_u64() % 4 == 0 {
            pa.excite(0).unwrap();
            pb.excite(0).unwrap();
        }
        let dt = rng.range(0.0, 0.05) as f32;
        pa.advance(dt).unwrap();
        pb.advance(dt).unwrap();
        // The IRFs are stored in another order, but the one chosen starts at the same
        // state and plays the same samples.
        assert_eq!(pa.reduced_state(), pb.reduced_state(), "step {step}");
    }
}

#[test]
fn auto_leaves_the_index_out_of_small_libraries() {
    let small = library(100, 8, Choice::Auto);
    assert!(section_table(&small).iter().all(|s| s.0 != "LKIX"));
    let large = library(1_000, 8, Choice::Auto);
    assert!(section_table(&large).iter().any(|s| s.0 == "LKIX"));
}

/// Opens `bytes` with one u32 of the index section replaced (and the checksum resealed).
fn with_word(bytes: &[u8], word: usize, value: u32) -> Result<(), Status> {
    let (_, _, offset, _) = section_table(bytes).into_iter().find(|s| s.0 == "LKIX").unwrap();
    let mut b = bytes.to_vec();
    let at = offset as usize + 4 * word;
    b[at..at + 4].copy_from_slice(&value.to_le_bytes());
    seal(&mut b);
    Portrait::open(&AlignedBytes::new(&b)).map(|_| ())
}

/// Word offsets inside the `LKIX` section of a portrait with one excitation and one
/// force (entries 0 and 1), M box coordinates and `nodes` nodes.
struct Layout {
    m: usize,
    nodes: usize,
}

impl Layout {
    const ENTRIES: usize = 2;
    fn entry(&self, e: usize, field: usize) -> usize {
        4 + 4 * e + field
    }
    fn axis(&self, e: usize, k: usize) -> usize {
        4 + 4 * Self::ENTRIES + self.m * e + k
    }
    fn node(&self, n: usize, field: usize) -> usize {
        4 + 4 * Self::ENTRIES + self.m * Self::ENTRIES + 4 * n + field
    }
    /// Coordinate k of node n's box (low corner 0..M, high corner M..2M).
    fn corner(&self, n: usize, k: usize) -> usize {
        self.node(self.nodes, 0) + 2 * self.m * n + k
    }
    fn point(&self, i: usize, k: usize) -> usize {
        self.corner(self.nodes, 0) + self.m * i + k
    }
}

#[test]
fn a_damaged_index_is_refused() {
    let bytes = library(600, 4, Choice::On);
    let p = Portrait::open(&bytes).unwrap();
    let index = p.lookup_index().unwrap();
    let at = Layout { m: index.axes(0).unwrap().len(), nodes: index.tree(0).unwrap().1 as usize };
    let malformed = Err(Status::QV_ERROR_MALFORMED);
    assert_eq!(with_word(&bytes, at.entry(0, 3), 0), Ok(()), "rewriting a reserved zero changes nothing");
    // Depth beyond the format's bound, or below the tree's; more box axes than 2r.
    assert_eq!(with_word(&bytes, 0, 49), malformed);
    assert_eq!(with_word(&bytes, 0, 1), malformed);
    assert_eq!(with_word(&bytes, 2, 33), malformed);
    // A child that points back at its parent (a cycle), or past the tree.
    assert_eq!(with_word(&bytes, at.node(0, 0), 0), malformed);
    assert_eq!(with_word(&bytes, at.node(0, 1), 1 << 20), malformed);
    // A node kind that does not exist.
    assert_eq!(with_word(&bytes, at.node(0, 2), 7), malformed);
    // A box axis repeated (its gap would count twice) or past 2r.
    let second = index.axes(0).unwrap()[1];
    assert_eq!(with_word(&bytes, at.axis(0, 0), second), malformed);
    assert_eq!(with_word(&bytes, at.axis(0, 0), 8), malformed);
    // A box that misses a start below it, one that pokes out of its parent's, one
    // turned inside out, and a NaN corner.
    assert_eq!(with_word(&bytes, at.corner(0, 0), 1.0e9f32.to_bits()), malformed);
    assert_eq!(with_word(&bytes, at.corner(1, at.m), 1.0e9f32.to_bits()), malformed);
    assert_eq!(with_word(&bytes, at.corner(at.nodes - 1, 1), 1.0e9f32.to_bits()), malformed);
    assert_eq!(with_word(&bytes, at.corner(0, 0), f32::NAN.to_bits()), Err(Status::QV_ERROR_NOT_FINITE));
    // A compact point that is not its start's coordinate.
    assert_eq!(with_word(&bytes, at.point(5, 0), 0.123f32.to_bits()), malformed);
    // A root out of range, a point range that does not follow on, reserved words.
    assert_eq!(with_word(&bytes, at.entry(0, 0), 1 << 20), malformed);
    assert_eq!(with_word(&bytes, at.entry(0, 2), 1), malformed);
    assert_eq!(with_word(&bytes, at.entry(1, 3), 1), malformed);
}

#[test]
fn leaves_that_miss_or_repeat_an_irf_are_refused() {
    let bytes = library(600, 4, Choice::On);
    let p = Portrait::open(&bytes).unwrap();
    let index = p.lookup_index().unwrap();
    let (root, end) = index.tree(0).unwrap();
    let (leaf, first, count) = (root..end)
        .find_map(|n| match index.node(n) {
            Some(Node::Leaf { first, count, .. }) => Some((n as usize, first, count)),
            _ => None,
        })
        .unwrap();
    let at = Layout { m: index.axes(0).unwrap().len(), nodes: end as usize };
    assert_eq!(with_word(&bytes, at.node(leaf, 0), first + 1), Err(Status::QV_ERROR_MALFORMED));
    assert_eq!(with_word(&bytes, at.node(leaf, 1), count + 1), Err(Status::QV_ERROR_MALFORMED));
    assert_eq!(with_word(&bytes, at.node(leaf, 1), 0), Err(Status::QV_ERROR_MALFORMED));
}
