//! Phase-portrait sampling: first every excitation from every rest state a body can be
//! hit in (so a hit on a body standing still always finds its own IRF), then random
//! walks through the palette that never wait for rest; each hit is followed by a chain
//! of continuation IRFs until the body is near rest. A walk's first hit lands on the body
//! at rest, which the runs from rest already hold: the walk takes it from there and
//! records only what follows. Runs are independent (walks seeded by scene seed and walk
//! index), run in parallel, and are checkpointed one file each, so an interrupted bake
//! resumes and shards merge.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;

use crate::pack::Entry;
use crate::rng::SplitMix;
use crate::scene::Scene;
use crate::sim::{SimError, Simulator, StepReport, Timings};

/// One recorded IRF, in displacements from the rest shape (tet vertices, metres).
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedIrf {
    pub entry: Entry,
    /// Displacement and velocity just before the impulse, 3 per vertex.
    pub start_u: Vec<f32>,
    pub start_v: Vec<f32>,
    /// Displacements and velocities at each sample (3V floats per sample).
    pub u: Vec<f32>,
    pub v: Vec<f32>,
    /// Samples at which some vertex was within the barrier band of an obstacle (not
    /// stored in checkpoints).
    pub contact_samples: usize,
}

impl RecordedIrf {
    pub fn samples(&self, vertices: usize) -> usize {
        self.u.len() / (3 * vertices)
    }
}

/// What the simulator spent on a run: its steps, the work of all of them together, and
/// the time their solves spent in each part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Effort {
    pub steps: usize,
    pub work: StepReport,
    pub seconds: Timings,
}

impl Effort {
    fn step(&mut self, r: StepReport) {
        self.steps += 1;
        self.work += r;
    }
}

impl std::ops::AddAssign for Effort {
    fn add_assign(&mut self, o: Self) {
        self.steps += o.steps;
        self.work += o.work;
        self.seconds += o.seconds;
    }
}

/// What sampling needs besides the scene.
pub struct Sampler<'a, S> {
    pub scene: &'a Scene,
    pub simulator: &'a S,
    pub excitation_force: &'a [usize],
    /// Rest positions of each force (index 0 = no force).
    pub rest_states: &'a [Vec<DVec3>],
    /// Counts every step simulated, as it is taken (the bake's forecast reads it).
    pub steps: &'a AtomicU64,
}

fn flatten(x: &[DVec3], reference: &[DVec3]) -> Vec<f32> {
    x.iter()
        .zip(reference)
        .flat_map(|(a, b)| {
            let d = a - b;
            [d.x as f32, d.y as f32, d.z as f32]
        })
        .collect()
}

fn flatten_v(v: &[DVec3]) -> Vec<f32> {
    v.iter().flat_map(|d| [d.x as f32, d.y as f32, d.z as f32]).collect()
}

impl<S: Simulator> Sampler<'_, S> {
    fn steps_per_sample(&self) -> usize {
        self.scene.sampling.sample_every
    }

    /// Records `duration_s` of motion from the simulator's current state.
    fn record(&self, sim: &mut S, entry: Entry, duration_s: f64, start_u: Vec<f32>, start_v: Vec<f32>, effort: &mut Effort) -> Result<RecordedIrf, SimError> {
        let rest = sim.rest_positions().to_vec();
        let every = self.steps_per_sample();
        let intervals = ((duration_s / (sim.dt_s() * every as f64)).round() as usize).max(1);
        let mut u = flatten(sim.positions(), &rest);
        let mut v = flatten_v(sim.velocities());
        let mut contact_samples = 0;
        for _ in 0..intervals {
            for _ in 0..every {
                effort.step(sim.step()?);
            }
            self.steps.fetch_add(every as u64, Ordering::Relaxed);
            contact_samples += sim.in_contact() as usize;
            u.extend(flatten(sim.positions(), &rest));
            v.extend(flatten_v(sim.velocities()));
        }
        Ok(RecordedIrf { entry, start_u, start_v, u, v, contact_samples })
    }

    fn near_rest(&self, sim: &S, force: usize) -> bool {
        let tolerance = self.scene.sampling.rest_fraction * sim.extent_m();
        let rest = &self.rest_states[force];
        sim.positions().iter().zip(rest).all(|(x, r)| (x - r).length() < tolerance) && sim.velocities().iter().all(|v| v.length() < tolerance)
    }

    /// Fires excitation `e` on the simulator's current state and records its IRF, then
    /// (with `chain`) the continuation chain from the IRF's end until near rest (pushed
    /// onto `irfs`). Returns the excitation's IRF (not pushed: the caller may rewind into
    /// it).
    fn hit(&self, sim: &mut S, e: usize, chain: bool, irfs: &mut Vec<RecordedIrf>, effort: &mut Effort) -> Result<RecordedIrf, SimError> {
        let rest = sim.rest_positions().to_vec();
        let force = self.excitation_force[e];
        let start_u = flatten(sim.positions(), &rest);
        let start_v = flatten_v(sim.velocities());
        sim.apply_impulse(&self.scene.excitations[e].impulse(sim.rest_positions(), sim.masses()))?;
        sim.set_force(force)?;
        let duration = self.scene.excitations[e].duration_s;
        let irf = self.record(sim, Entry::Excitation(e as u32), duration, start_u, start_v, effort)?;
        let mut links = 0;
        while chain && links < self.scene.sampling.max_chain && !self.near_rest(sim, force) {
            let su = flatten(sim.positions(), &rest);
            let sv = flatten_v(sim.velocities());
            let c = self.record(sim, Entry::Continuation(force as u32), self.scene.sampling.continuation_s, su, sv, effort)?;
            irfs.push(c);
            links += 1;
        }
        Ok(irf)
    }

    /// Excitation `e` fired on the body at rest under force `k`, with its continuation
    /// chain: the IRF a hit on a body standing still finds.
    pub fn from_rest(&self, e: usize, k: usize) -> Result<(Vec<RecordedIrf>, Effort), SimError> {
        let mut sim = self.simulator.clone();
        sim.take_timings(); // the original's, not this run's
        sim.set_state(&self.rest_states[k], &vec![DVec3::ZERO; sim.vertex_count()])?;
        sim.set_force(k)?;
        let (mut irfs, mut effort) = (Vec::new(), Effort::default());
        let irf = self.hit(&mut sim, e, true, &mut irfs, &mut effort)?;
        irfs.insert(0, irf);
        effort.seconds = sim.take_timings();
        Ok((irfs, effort))
    }

    /// One walk: from rest under no force, `hits_per_walk` random excitations, each next
    /// one at a random gap into the previous IRF; a continuation chain after every IRF.
    /// A `burst` walk fires its hits at short gaps (see `SamplingSpec::burst_share`) and
    /// chains only after its last: between hits of a burst the body never gets to play
    /// a continuation, and where a burst ends is where another, shorter one ends.
    /// `opening` says how the first hit is had (see `Opening`); the walk from there on is
    /// the same bits either way.
    pub fn walk(&self, seed: u64, burst: bool, opening: Opening<'_>, mut progress: impl FnMut(usize)) -> Result<Walk, SimError> {
        let mut rng = SplitMix(seed);
        let mut sim = self.simulator.clone();
        sim.take_timings(); // the original's, not this walk's
        sim.set_state(&self.rest_states[0], &vec![DVec3::ZERO; sim.vertex_count()])?;
        sim.set_force(0)?;
        let rest = sim.rest_positions().to_vec();
        let (mut irfs, mut effort, mut reused) = (Vec::new(), Effort::default(), false);
        let spec = &self.scene.sampling;
        for hit in 0..spec.hits_per_walk {
            // A declared excitation, then one of its strengths: each declared excitation
            // gets its share of the walk whatever its number of levels.
            let draw = rng.next_u64();
            let e = self.scene.draw_entry(draw, || rng.next_u64());
            let last = hit + 1 == spec.hits_per_walk;
            let from_rest = match opening {
                Opening::FromRest(load) if hit == 0 => Some(load),
                _ => None,
            };
            let irf = match from_rest.map(|load| load(e)) {
                Some(Some(irf)) => {
                    // The state the simulated hit leaves, but for where the rewind below
                    // puts the body: its force.
                    sim.set_force(self.excitation_force[e])?;
                    reused = true;
                    irf
                }
                Some(None) => self.hit(&mut sim, e, !burst || last, &mut Vec::new(), &mut effort)?,
                None => self.hit(&mut sim, e, !burst || last, &mut irfs, &mut effort)?,
            };
            // The next hit lands at a random gap into this IRF (in samples, from its
            // first): rewind to that sample.
            let samples = irf.samples(sim.vertex_count());
            let fraction = |f: f64| (f * (samples - 1) as f64).round() as usize;
            let (lo, hi) = if burst { (0, fraction(spec.burst_gap_fraction)) } else { (fraction(spec.min_gap_fraction).max(1), samples - 1) };
            let gap = (lo + (rng.next_u64() as usize) % (hi + 1 - lo)).min(samples - 1);
            let at = |data: &[f32], s: usize| -> Vec<DVec3> {
                data[s * 3 * rest.len()..(s + 1) * 3 * rest.len()].chunks_exact(3).map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)).collect()
            };
            let x: Vec<DVec3> = at(&irf.u, gap).iter().zip(&rest).map(|(d, r)| r + d).collect();
            let v = at(&irf.v, gap);
            sim.set_state(&x, &v)?;
            if from_rest.is_none() {
                irfs.push(irf);
            }
            progress(1);
        }
        effort.seconds = sim.take_timings();
        Ok(Walk { irfs, effort, reused })
    }
}

/// How a walk has its first hit, on the body at rest under no force.
#[derive(Clone, Copy)]
pub enum Opening<'f> {
    /// Simulated and recorded like every other hit (a library without hits from rest).
    Record,
    /// The library's run of that excitation from the rest state of no force holds this
    /// IRF and its chain bit for bit (the same simulation of the same state): take the
    /// IRF from `load` (a finished run's checkpoint) where it is there, else simulate
    /// it; record neither, so the walk does not depend on which happened.
    FromRest(&'f (dyn Fn(usize) -> Option<RecordedIrf> + Sync)),
}

/// What a walk recorded, what the simulator spent on it, and whether it took its first
/// hit from a run from rest instead of simulating it.
pub struct Walk {
    pub irfs: Vec<RecordedIrf>,
    pub effort: Effort,
    pub reused: bool,
}

/// One unit of sampling, checkpointed on its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Run {
    /// Excitation `excitation` from the rest state of force `force`.
    FromRest { excitation: usize, force: usize },
    /// Random walk `w`.
    Walk(usize),
}

impl std::fmt::Display for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Run::FromRest { excitation, force } => write!(f, "excitation {excitation} from the rest state of force {force}"),
            Run::Walk(w) => write!(f, "walk {w}"),
        }
    }
}

/// The (excitation, force) pairs a body can be hit in at rest: every excitation from the
/// rest state of no force and of each force some excitation switches on.
pub fn rest_runs(excitations: usize, excitation_force: &[usize]) -> Vec<Run> {
    let mut forces: Vec<usize> = std::iter::once(0).chain(excitation_force.iter().copied()).collect();
    forces.sort_unstable();
    forces.dedup();
    forces.iter().flat_map(|&force| (0..excitations).map(move |excitation| Run::FromRest { excitation, force })).collect()
}

/// Everything the library is made of: the rest runs (when `from_rest`), then walks
/// 0..walks.
pub fn library_runs(from_rest: bool, excitations: usize, excitation_force: &[usize], walks: usize) -> Vec<Run> {
    let rest = if from_rest { rest_runs(excitations, excitation_force) } else { Vec::new() };
    rest.into_iter().chain((0..walks).map(Run::Walk)).collect()
}

/// A checkpoint directory beside the output: one file per finished walk.
pub struct Checkpoints {
    pub dir: PathBuf,
    /// `runs_key` of the scene and body: checkpoints of another are never reused.
    pub scene_hash: u64,
}

/// Where the runs of a bake writing `output` are checkpointed: `output` + `.bake`.
pub fn checkpoint_dir(output: &Path) -> PathBuf {
    let mut dir = output.as_os_str().to_owned();
    dir.push(".bake");
    PathBuf::from(dir)
}

/// What every run's recording depends on, hashed (FNV-1a): the scene as parsed, less what
/// no run reads (`[reduction]`, `[output]`, `[transfer]`, the number of walks and the
/// tuning scripts: walk n is the same walk in a bake of any length), and the body the
/// simulator holds (its rest positions and masses, so an edited mesh file behind an
/// unchanged path counts). Comments, layout, key order, another output choice or more
/// walks keep the finished runs; any change to the body, material, forces, palette or
/// sampling records them again.
fn runs_key<S: Simulator>(scene: &Scene, simulator: &S) -> u64 {
    let mut read = scene.clone();
    read.sampling.walks = 0;
    read.sampling.tuning_scripts = 0;
    read.reduction = Default::default();
    read.output = Default::default();
    read.transfer = Default::default();
    let body = simulator.rest_positions().iter().flat_map(|p| p.to_array()).chain(simulator.masses().iter().copied());
    let bytes = format!("{read:?}").into_bytes().into_iter().chain(body.flat_map(f64::to_le_bytes));
    bytes.fold(0xcbf2_9ce4_8422_2325u64, |hash, b| (hash ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

/// 02: walks no longer record their first hit when the library has it from rest, so
/// checkpoints of an earlier baker are simulated again rather than mixed in.
const WALK_MAGIC: &[u8; 8] = b"QVWALK02";

impl Checkpoints {
    /// The directory beside `output`, for the runs of `scene` on `simulator`'s body.
    pub fn new<S: Simulator>(output: &Path, scene: &Scene, simulator: &S) -> Self {
        Self { dir: checkpoint_dir(output), scene_hash: runs_key(scene, simulator) }
    }

    fn path(&self, run: Run) -> PathBuf {
        match run {
            Run::FromRest { excitation, force } => self.dir.join(format!("rest-{excitation:03}-{force:03}.bin")),
            Run::Walk(w) => self.dir.join(format!("walk-{w:05}.bin")),
        }
    }

    /// Simulated steps of a finished run, if its checkpoint exists and belongs to this
    /// scene (reads only the header).
    pub fn steps(&self, run: Run) -> Option<usize> {
        let mut head = [0u8; 24];
        std::fs::File::open(self.path(run)).ok()?.read_exact(&mut head).ok()?;
        let word = |i: usize| u64::from_le_bytes(head[i..i + 8].try_into().unwrap_or([0; 8]));
        (&head[..8] == WALK_MAGIC && word(8) == self.scene_hash).then(|| word(16) as usize)
    }

    /// A finished run, if its checkpoint exists and belongs to this scene.
    pub fn load(&self, run: Run) -> Option<(Vec<RecordedIrf>, usize)> {
        let mut bytes = Vec::new();
        std::fs::File::open(self.path(run)).ok()?.read_to_end(&mut bytes).ok()?;
        decode(&bytes, self.scene_hash)
    }

    /// Writes a run atomically (temporary file, then rename).
    pub fn store(&self, run: Run, irfs: &[RecordedIrf], steps: usize) -> std::io::Result<()> {
        std::fs::create_dir_all(&self.dir)?;
        let tmp = self.path(run).with_extension("tmp");
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&encode(irfs, steps, self.scene_hash))?;
        f.sync_all()?;
        std::fs::rename(tmp, self.path(run))
    }
}

fn encode(irfs: &[RecordedIrf], steps: usize, hash: u64) -> Vec<u8> {
    let mut out = WALK_MAGIC.to_vec();
    out.extend(hash.to_le_bytes());
    out.extend((steps as u64).to_le_bytes());
    out.extend((irfs.len() as u64).to_le_bytes());
    for irf in irfs {
        let (kind, index) = match irf.entry {
            Entry::Excitation(e) => (0u32, e),
            Entry::Continuation(k) => (1u32, k),
        };
        out.extend(kind.to_le_bytes());
        out.extend(index.to_le_bytes());
        for data in [&irf.start_u, &irf.start_v, &irf.u, &irf.v] {
            out.extend((data.len() as u64).to_le_bytes());
            out.extend(data.iter().flat_map(|x| x.to_le_bytes()));
        }
    }
    out
}

fn decode(bytes: &[u8], hash: u64) -> Option<(Vec<RecordedIrf>, usize)> {
    let mut at = 0usize;
    let mut take = |n: usize| -> Option<&[u8]> {
        let s = bytes.get(at..at + n)?;
        at += n;
        Some(s)
    };
    if take(8)? != WALK_MAGIC {
        return None;
    }
    let word = |b: &[u8]| u64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
    if word(take(8)?) != hash {
        return None;
    }
    let steps = word(take(8)?) as usize;
    let count = word(take(8)?) as usize;
    let mut irfs = Vec::with_capacity(count.min(1 << 20));
    for _ in 0..count {
        let kind = u32::from_le_bytes(take(4)?.try_into().ok()?);
        let index = u32::from_le_bytes(take(4)?.try_into().ok()?);
        let mut arrays = Vec::new();
        for _ in 0..4 {
            let n = word(take(8)?) as usize;
            let raw = take(n.checked_mul(4)?)?;
            arrays.push(raw.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect::<Vec<f32>>());
        }
        let v = arrays.pop()?;
        let u = arrays.pop()?;
        let start_v = arrays.pop()?;
        let start_u = arrays.pop()?;
        let entry = if kind == 0 { Entry::Excitation(index) } else { Entry::Continuation(index) };
        irfs.push(RecordedIrf { entry, start_u, start_v, u, v, contact_samples: 0 });
    }
    Some((irfs, steps))
}
