//! The bake pipeline: scene → rest states → sampled phase portrait → mass-PCA basis →
//! tabulated, quantised IRFs → portrait blob, with a report of what each stage cost.

use std::path::Path;
use std::time::Instant;

use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use quaver::sections::{bounds, normal_basis, triangles};
use quaver::{Encoding, Portrait};
use rayon::prelude::*;

use crate::aligned::AlignedBytes;
use crate::error::{Error, Result};
use crate::pack::{self, Choice, Entry, ExcitationData, ForceData, IrfData, PackOptions, PortraitData};
use crate::reduce::{mass_pca, with_rest, Basis, Snapshots};
use crate::sample::{library_runs, Checkpoints, Effort, Opening, Run, Sampler};
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;

/// How to run a bake.
#[derive(Clone, Copy, Debug, Default)]
pub struct BakeOptions {
    /// Run only walks w with w % n == i, checkpoint them, and stop (`--shard i/n`).
    pub shard: Option<(usize, usize)>,
    pub quiet: bool,
}

/// What a bake did, stage by stage.
#[derive(Clone, Debug, Default)]
pub struct BakeReport {
    /// What simulated it (`Simulator::summary`).
    pub simulator: String,
    pub render_vertices: usize,
    /// The render asset's primitives and what of it was kept or left out, the up axis
    /// and gravity used, and any warning about them: one line each.
    pub input: Vec<String>,
    pub seconds_setup: f64,
    pub seconds_sampling: f64,
    pub seconds_reduction: f64,
    pub seconds_tabulation: f64,
    /// The steps simulated by this bake (not resumed) and their Newton work, and the sum
    /// of its runs' own wall times: over `seconds_sampling`, the speed-up the parallel
    /// runs achieved.
    pub effort_now: Effort,
    pub run_seconds: f64,
    /// Runs (walks and hits from rest) simulated in this bake, and resumed from
    /// checkpoints.
    pub walks_run: usize,
    pub walks_resumed: usize,
    /// The (excitation, force) pairs recorded from rest, by name.
    pub from_rest: Vec<(String, String)>,
    pub simulated_steps: usize,
    /// Samples (of walks simulated in this run) with a vertex inside the contact band.
    pub contact_samples: usize,
    pub excitation_irfs: usize,
    pub continuation_irfs: usize,
    /// IRFs left out because an earlier IRF of their entry starts from the same state.
    pub repeated_irfs: usize,
    /// Walks (simulated in this bake) that took their first hit from the run of that
    /// excitation from rest instead of simulating it again.
    pub openings_reused: usize,
    pub r: usize,
    /// Modes spanning the rest states (the rest are PCA modes of the motion).
    pub rest_modes: usize,
    /// Captured fraction of the motion's energy for 1, 2, … PCA modes.
    pub captured: Vec<f64>,
    pub tau_c_s: f32,
    pub lambda_per_s: f32,
    /// Largest decoding error of each encoding, relative to the RMS of q.
    pub quantisation: Vec<(Encoding, f64)>,
    /// What an f16 basis (`[output] basis = "blocked-f16"`) would cost in positions over
    /// every stored sample: (max m, RMS m, RMS relative to the RMS motion).
    pub basis_f16: (f64, f64, f64),
    /// The lookup candidates scored on the tuning scripts, best first, and the coverage
    /// of each regime (empty: no tuning scripts, the rules of thumb were kept).
    pub tuning: crate::tune::Tuning,
    /// The radiance transfer's fit, when the scene asks for it.
    pub transfer: Option<crate::transfer::TransferReport>,
    pub sections: Vec<(String, u64)>,
    pub portrait_bytes: usize,
    /// True when only a shard was sampled (no portrait written).
    pub shard_only: bool,
}

pub(crate) fn bar(quiet: bool, len: u64, message: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(len);
    b.set_style(ProgressStyle::with_template("{msg:>12} [{bar:30}] {pos}/{len} {elapsed_precise} ETA {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()));
    b.set_message(message.to_string());
    b
}

/// A spinner with the stage's name and its elapsed time, for stages without a count.
fn spinner(quiet: bool, message: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let s = ProgressBar::new_spinner();
    s.set_style(ProgressStyle::with_template("{spinner} {msg} {elapsed_precise}").unwrap_or_else(|_| ProgressStyle::default_spinner()));
    s.set_message(message.to_string());
    s.enable_steady_tick(std::time::Duration::from_millis(250));
    s
}

/// Every sampled displacement as motion about the rest state of the force it plays
/// under, streamed run by run from the checkpoint files (so only one run's
/// trajectories are in memory at a time).
struct WalkSnapshots<'a> {
    checkpoints: &'a Checkpoints,
    runs: &'a [Run],
    rest_u: &'a [Vec<f32>],
    excitation_force: &'a [usize],
    dimension: usize,
}

impl Snapshots for WalkSnapshots<'_> {
    fn dimension(&self) -> usize {
        self.dimension
    }
    fn for_each(&self, visit: &mut dyn FnMut(usize, &[f32])) {
        let mut s = 0;
        let mut motion = vec![0.0f32; self.dimension];
        for &run in self.runs {
            for irf in self.checkpoints.load(run).map(|(irfs, _)| irfs).unwrap_or_default() {
                let force = match irf.entry {
                    Entry::Excitation(e) => self.excitation_force[e as usize],
                    Entry::Continuation(k) => k as usize,
                };
                for u in irf.u.chunks_exact(self.dimension) {
                    motion.iter_mut().zip(u).zip(&self.rest_u[force]).for_each(|((m, x), r)| *m = x - r);
                    visit(s, &motion);
                    s += 1;
                }
            }
        }
    }
}

/// The simulator, the rest state of every force, and the reduction's inputs.
struct Stage<S> {
    setup: Setup<S>,
    rest_states: Vec<Vec<DVec3>>,
    /// Rest states as displacements from the rest shape (3V each).
    rest_u: Vec<Vec<f32>>,
    /// Lumped mass per DOF (3V).
    mass: Vec<f64>,
}

fn stage<S: Simulator>(scene: &Scene, setup: Setup<S>) -> Result<Stage<S>> {
    let sim = &setup.simulator;
    // Rest state of every force: static equilibrium from the rest shape.
    let mut rest_states = Vec::new();
    for k in 0..=scene.forces.len() {
        let mut s = sim.clone();
        let during = || format!("rest state of force {k}");
        s.set_force(k).map_err(|e| Error::simulation(during(), e))?;
        s.solve_static().map_err(|e| Error::simulation(during(), e))?;
        rest_states.push(s.positions().to_vec());
    }
    let rest = sim.rest_positions();
    let rest_u = rest_states
        .iter()
        .map(|x| {
            x.iter()
                .zip(rest)
                .flat_map(|(a, b)| {
                    let d = a - b;
                    [d.x as f32, d.y as f32, d.z as f32]
                })
                .collect()
        })
        .collect();
    let mass = sim.masses().iter().flat_map(|&m| [m, m, m]).collect();
    Ok(Stage { setup, rest_states, rest_u, mass })
}

/// The runs of a library of `walks` walks: the hits from rest (when the scene records
/// them), then the walks.
fn runs<S>(scene: &Scene, setup: &Setup<S>, walks: usize) -> Vec<Run> {
    library_runs(scene.sampling.from_rest, scene.excitations.len(), &setup.excitation_force, walks)
}

/// The runs of `runs` without a readable checkpoint, named.
fn missing(checkpoints: &Checkpoints, runs: &[Run]) -> Vec<String> {
    runs.iter().filter(|&&run| checkpoints.load(run).is_none()).map(|run| run.to_string()).collect()
}

/// The basis of the hits from rest and the first `walks` walks.
fn reduce<S>(scene: &Scene, stage: &Stage<S>, checkpoints: &Checkpoints, walks: usize) -> Basis {
    let runs = runs(scene, &stage.setup, walks);
    let snapshots =
        WalkSnapshots { checkpoints, runs: &runs, rest_u: &stage.rest_u, excitation_force: &stage.setup.excitation_force, dimension: stage.mass.len() };
    let max_r = scene.reduction.max_r;
    let motion = mass_pca(&snapshots, &stage.mass, max_r, scene.reduction.energy_tolerance, scene.reduction.power_iterations, scene.sampling.seed);
    with_rest(motion, &stage.rest_u, &stage.mass, max_r)
}

/// One point of a sweep: a portrait made from the same sampled walks with one knob turned.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub label: String,
    /// Modes kept (≤ the baked r); `None` keeps the baked r.
    pub r: Option<usize>,
    /// Walks whose IRFs go into the library (the first `walks` of the bake).
    pub walks: usize,
    pub encoding: Encoding,
    /// Multiplies the baked λ.
    pub lambda_scale: f32,
    /// Made as a bake of only `walks` walks would make it: the basis reduced from its own
    /// walks and τ_c, λ tuned on its own library. Otherwise every variant shares the
    /// basis of all the bake's walks and keeps the rules of thumb.
    pub as_baked: bool,
}

/// The sweeps of `quaver eval --sweep`: r, library size, quantisation, λ.
pub fn standard_variants(scene: &Scene, baked_r: usize) -> Vec<Variant> {
    let base = Variant { label: String::new(), r: None, walks: scene.sampling.walks, encoding: Encoding::F32, lambda_scale: 1.0, as_baked: false };
    let mut out = Vec::new();
    let mut rs: Vec<usize> = [1, 2, 3, 5].into_iter().filter(|&r| r < baked_r).collect();
    rs.push(baked_r);
    for r in rs {
        out.push(Variant { label: format!("r={r}"), r: Some(r), ..base.clone() });
    }
    let mut walks = scene.sampling.walks;
    while walks > 1 {
        walks /= 2;
        out.push(Variant { label: format!("walks={walks}"), walks, ..base.clone() });
    }
    for (name, encoding) in [("f16", Encoding::F16), ("fixed16", Encoding::Fixed16)] {
        out.push(Variant { label: name.into(), encoding, ..base.clone() });
    }
    for scale in [0.25f32, 4.0] {
        out.push(Variant { label: format!("lambda x{scale}"), lambda_scale: scale, ..base.clone() });
    }
    out
}

/// What a sweep makes from a finished bake: the basis over the simulation mesh (for the
/// reduced-simulation baseline) and one portrait per variant.
pub struct Sweep {
    pub basis: Basis,
    /// A variant whose library lacks an excitation (too few walks) comes back as an error.
    pub portraits: Vec<(Variant, Result<Vec<u8>>)>,
}

/// Portraits of `variants`, from the walks a finished bake of `scene` left in
/// `output`'s checkpoint directory (no simulation is rerun).
pub fn variants<S: Simulator>(scene: &Scene, setup: Setup<S>, output: &Path, variants: &[Variant]) -> Result<Sweep> {
    let stage = stage(scene, setup)?;
    let checkpoints = Checkpoints::new(output, scene, &stage.setup.simulator);
    let missing = missing(&checkpoints, &runs(scene, &stage.setup, scene.sampling.walks));
    if !missing.is_empty() {
        return Err(Error::MissingWalks { dir: checkpoints.dir.clone(), walks: missing });
    }
    let basis = reduce(scene, &stage, &checkpoints, scene.sampling.walks);
    let mut out = Vec::new();
    for v in variants {
        let own;
        let basis = if v.as_baked {
            own = reduce(scene, &stage, &checkpoints, v.walks.clamp(1, scene.sampling.walks));
            &own
        } else {
            &basis
        };
        let r = v.r.unwrap_or(basis.rank()).clamp(1, basis.rank());
        let truncated = Basis {
            modes: basis.modes[..r].to_vec(),
            rest_modes: basis.rest_modes.min(r),
            captured: basis.captured.clone(),
            singular_values: basis.singular_values.clone(),
        };
        let mut report = BakeReport::default();
        let mut data = tabulate(
            scene,
            &stage.setup,
            &truncated,
            &stage.mass,
            &checkpoints,
            &runs(scene, &stage.setup, v.walks.clamp(1, scene.sampling.walks)),
            &stage.rest_u,
            &mut report,
        );
        if v.as_baked {
            let options = scene.output.pack_options(v.encoding);
            crate::tune::tune_lookup(scene, &stage.setup, &mut data, &options, scene.sampling.tuning_scripts, basis, &stage.mass)?;
        }
        data.lambda_per_s *= v.lambda_scale;
        let bytes = pack::write(&data, &scene.output.pack_options(v.encoding)).map_err(Error::from);
        out.push((v.clone(), bytes));
    }
    Ok(Sweep { basis, portraits: out })
}

/// Steps simulated by the hits from rest and the first `walks` walks of the bake whose
/// checkpoints sit beside `output` (runs without a checkpoint count 0).
pub fn budget_steps<S: Simulator>(scene: &Scene, setup: &Setup<S>, output: &Path, walks: usize) -> usize {
    let checkpoints = Checkpoints::new(output, scene, &setup.simulator);
    runs(scene, setup, walks).into_iter().filter_map(|run| checkpoints.steps(run)).sum()
}

fn walk_seed(seed: u64, walk: usize) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (walk as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03)
}

/// Bakes `scene` (simulated by the FEM) into `output` (or, with a shard, only its walks'
/// checkpoints).
pub fn bake(scene: &Scene, base_dir: &Path, output: &Path, options: BakeOptions) -> Result<BakeReport> {
    let t0 = Instant::now();
    let setup = scene.build(base_dir)?;
    bake_setup(scene, setup, output, options, t0)
}

/// One sampling run's outcome: what it simulated (only its steps when resumed), samples
/// in contact, its time, and whether a walk took its first hit from a run from rest.
struct Ran {
    effort: Effort,
    resumed: bool,
    contact: usize,
    seconds: f64,
    reused: bool,
}

/// Bakes `scene` with the simulator of `setup`: the palette, sampling, reduction and
/// output of the scene, whatever simulates it. `t0` is when setup began.
pub fn bake_setup<S: Simulator>(scene: &Scene, setup: Setup<S>, output: &Path, options: BakeOptions, t0: Instant) -> Result<BakeReport> {
    let mut report = BakeReport { input: input_lines(scene, &setup), ..Default::default() };
    let spin = spinner(options.quiet, "setup: the rest state of every force (static solves)");
    let stage = stage(scene, setup)?;
    spin.finish_and_clear();
    let (sim, rest_states) = (&stage.setup.simulator, &stage.rest_states);
    report.simulator = sim.summary();
    report.seconds_setup = t0.elapsed().as_secs_f64();

    // Sampling, resumable walk by walk.
    let t1 = Instant::now();
    let checkpoints = Checkpoints::new(output, scene, sim);
    let sampler = Sampler { scene, simulator: sim, excitation_force: &stage.setup.excitation_force, rest_states };
    let all = runs(scene, &stage.setup, scene.sampling.walks);
    let mine: Vec<Run> = all.iter().enumerate().filter(|(i, _)| options.shard.is_none_or(|(s, n)| i % n == s)).map(|(_, &run)| run).collect();
    let hits_of = |run: &Run| match run {
        Run::FromRest { .. } => 1,
        Run::Walk(_) => scene.sampling.hits_per_walk as u64,
    };
    let progress = bar(options.quiet, mine.iter().map(hits_of).sum(), "sampling");
    // A walk's first hit lands on the body at rest under no force: where the library
    // has that hit from rest, the walk takes its IRF from that run's checkpoint.
    let opening_irf = |e: usize| checkpoints.load(Run::FromRest { excitation: e, force: 0 }).and_then(|(irfs, _)| irfs.into_iter().next());
    let opening = if scene.sampling.from_rest { Opening::FromRest(&opening_irf) } else { Opening::Record };
    // Each run: resumed from its checkpoint, or simulated and checkpointed. Only its
    // step count stays in memory; the trajectories are read back from disk when needed.
    // The runs from rest go first, so the walks find them.
    let one = |&run: &Run| -> Result<Ran> {
        if let Some(steps) = checkpoints.steps(run) {
            progress.inc(hits_of(&run));
            return Ok(Ran { effort: Effort { steps, ..Effort::default() }, resumed: true, contact: 0, seconds: 0.0, reused: false });
        }
        let started = Instant::now();
        let (irfs, effort, reused) = match run {
            Run::FromRest { excitation, force } => {
                sampler.from_rest(excitation, force).inspect(|_| progress.inc(1)).map(|(irfs, effort)| (irfs, effort, false))
            }
            Run::Walk(w) => sampler
                .walk(walk_seed(scene.sampling.seed, w), scene.sampling.is_burst(w), opening, |n| progress.inc(n as u64))
                .map(|walk| (walk.irfs, walk.effort, walk.reused)),
        }
        .map_err(|e| Error::simulation(run.to_string(), e))?;
        checkpoints.store(run, &irfs, effort.steps).map_err(|e| Error::io(&checkpoints.dir, e))?;
        Ok(Ran { effort, resumed: false, contact: irfs.iter().map(|i| i.contact_samples).sum(), seconds: started.elapsed().as_secs_f64(), reused })
    };
    let (rest_runs, walks): (Vec<Run>, Vec<Run>) = mine.iter().partition(|run| matches!(run, Run::FromRest { .. }));
    let mut results: Vec<Result<Ran>> = rest_runs.par_iter().map(one).collect();
    results.par_extend(walks.par_iter().map(one));
    progress.finish_and_clear();
    for r in results {
        let Ran { effort, resumed, contact, seconds, reused } = r?;
        report.openings_reused += reused as usize;
        report.simulated_steps += effort.steps;
        if !resumed {
            report.effort_now += effort;
            report.run_seconds += seconds;
        }
        report.walks_resumed += resumed as usize;
        report.contact_samples += contact;
    }
    report.walks_run = mine.len() - report.walks_resumed;
    let force_name = |k: usize| if k == 0 { "no force".to_string() } else { scene.forces[k - 1].name.clone() };
    report.from_rest = all
        .iter()
        .filter_map(|run| match *run {
            Run::FromRest { excitation, force } => Some((scene.excitations[excitation].name.clone(), force_name(force))),
            Run::Walk(_) => None,
        })
        .collect();
    report.seconds_sampling = t1.elapsed().as_secs_f64();
    if options.shard.is_some() {
        report.shard_only = true;
        return Ok(report);
    }
    // Every walk must be on disk and readable before the streaming passes rely on it.
    let missing = missing(&checkpoints, &all);
    if !missing.is_empty() {
        return Err(Error::MissingWalks { dir: checkpoints.dir.clone(), walks: missing });
    }

    // Reduction: mass-weighted PCA of all sampled displacements and the rest states.
    let t2 = Instant::now();
    let spin = spinner(options.quiet, "reduction: mass-weighted PCA of the motion");
    let basis = reduce(scene, &stage, &checkpoints, scene.sampling.walks);
    spin.finish_and_clear();
    let (rest_u, mass) = (&stage.rest_u, &stage.mass);
    report.r = basis.rank();
    report.captured = basis.captured.clone();
    report.rest_modes = basis.rest_modes;
    report.seconds_reduction = t2.elapsed().as_secs_f64();

    // Tabulation.
    let t3 = Instant::now();
    let spin = spinner(options.quiet, "tabulation: every IRF projected, each force linearised");
    let mut data = tabulate(scene, &stage.setup, &basis, mass, &checkpoints, &all, rest_u, &mut report);
    let options_for = |encoding| scene.output.pack_options(encoding);
    spin.set_message("tuning tau_c and lambda on held-out scripts");
    report.tuning =
        crate::tune::tune_lookup(scene, &stage.setup, &mut data, &options_for(scene.output.encoding()), scene.sampling.tuning_scripts, &basis, mass)?;
    report.tau_c_s = data.tau_c_s;
    report.lambda_per_s = data.lambda_per_s;
    if options_for(scene.output.encoding()).choice(quaver::sections::transfer::TAG) != Choice::Off {
        spin.finish_and_clear();
        let casting = bar(options.quiet, scene.transfer.states as u64, "transfer: ray casts at states across the library");
        let trial = [triangles::TAG, bounds::TAG, normal_basis::TAG].into_iter().fold(options_for(scene.output.encoding()), PackOptions::without);
        let played = crate::transfer::played_states(scene, &AlignedBytes::new(&pack::write(&data, &trial)?), &scene.transfer)?;
        let (transfer, transfer_report) = crate::transfer::bake_transfer(&data, &played, &scene.obstacle_shapes(), &scene.transfer, &|| casting.inc(1))
            .ok_or_else(|| Error::Setup("output.transfer: the render mesh has no triangles to cast rays against".into()))?;
        casting.finish_and_clear();
        data.transfer = Some(transfer);
        report.transfer = Some(transfer_report);
    }
    for encoding in [Encoding::F32, Encoding::F16, Encoding::Fixed16] {
        // The report reads only the trajectories: skip the renderer sections (bounds
        // reconstruct every vertex of every sample) in these three trial packs.
        spin.set_message(format!("trial pack in {encoding:?}"));
        let trial =
            [triangles::TAG, bounds::TAG, normal_basis::TAG, quaver::sections::transfer::TAG].into_iter().fold(options_for(encoding), PackOptions::without);
        let bytes = pack::write(&data, &trial)?;
        report.quantisation.push((encoding, quantisation_error(&data, &bytes)));
    }
    report.basis_f16 = basis_f16_error(&data);
    spin.set_message("the portrait");
    let bytes = pack::write(&data, &options_for(scene.output.encoding()))?;
    spin.finish_and_clear();
    report.sections = pack::section_table(&bytes).into_iter().map(|(tag, _, _, size)| (tag, size)).collect();
    report.portrait_bytes = bytes.len();
    let tmp = output.with_extension("qvp.tmp");
    std::fs::write(&tmp, &bytes).and_then(|_| std::fs::rename(&tmp, output)).map_err(|e| Error::io(output, e))?;
    report.seconds_tabulation = t3.elapsed().as_secs_f64();
    Ok(report)
}

#[allow(clippy::too_many_arguments)]
fn tabulate<S: Simulator>(
    scene: &Scene,
    setup: &Setup<S>,
    basis: &Basis,
    mass: &[f64],
    checkpoints: &Checkpoints,
    runs: &[Run],
    rest_u: &[Vec<f32>],
    report: &mut BakeReport,
) -> PortraitData {
    let (sim, embedding) = (&setup.simulator, &setup.embedding);
    let r = basis.rank();
    let rest = sim.rest_positions();
    // Render vertices: the tet vertices, or the surface carried barycentrically.
    let (rest_positions, render_basis): (Vec<f32>, Vec<f32>) = match embedding {
        None => (
            rest.iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(),
            (0..rest.len()).flat_map(|v| (0..r).flat_map(move |i| (0..3).map(move |a| basis.modes[i][3 * v + a] as f32))).collect(),
        ),
        Some(e) => {
            let carried = e.apply(rest);
            let positions = carried.iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
            let mut u = Vec::with_capacity(e.corners.len() * r * 3);
            for vertex in 0..e.corners.len() {
                for mode in &basis.modes {
                    for a in 0..3 {
                        u.push(e.apply_field(mode, a, vertex) as f32);
                    }
                }
            }
            (positions, u)
        }
    };
    report.render_vertices = rest_positions.len() / 3;
    let dim = 3 * rest.len();
    let rest_q: Vec<Vec<f32>> = rest_u.iter().map(|u| basis.project(mass, u)).collect();
    let mut sum_q2 = 0.0f64;
    let mut sum_v2 = 0.0f64;
    let mut projected: Vec<IrfData> = Vec::new();
    for &run in runs {
        let irfs = checkpoints.load(run).map(|(irfs, _)| irfs).unwrap_or_default();
        projected.par_extend(irfs.par_iter().map(|irf| {
            let q: Vec<f32> = irf.u.chunks_exact(dim).flat_map(|u| basis.project(mass, u)).collect();
            let qdot: Vec<f32> = irf.v.chunks_exact(dim).flat_map(|v| basis.project(mass, v)).collect();
            let mut start = basis.project(mass, &irf.start_u);
            start.extend(basis.project(mass, &irf.start_v));
            IrfData { entry: irf.entry, start, q, qdot }
        }));
    }
    for irf in &projected {
        // Motion about the rest state of the force the IRF plays under.
        let force = match irf.entry {
            Entry::Excitation(e) => scene.force_index(e as usize),
            Entry::Continuation(k) => k as usize,
        };
        sum_q2 += irf.q.chunks_exact(r).flat_map(|row| row.iter().zip(&rest_q[force]).map(|(a, b)| ((a - b) as f64).powi(2))).sum::<f64>();
        sum_v2 += irf.qdot.iter().map(|x| (*x as f64).powi(2)).sum::<f64>();
    }
    // An IRF whose start is bit for bit an earlier one's of the same entry is never
    // played: the lookup breaks ties by the lowest index, and the packer keeps the bake's
    // order within an entry. Walks that draw the same excitations at the same moments
    // repeat each other until their draws part (and, in a library without hits from
    // rest, every walk opening with one excitation repeats the first). Dropped after
    // τ_c, so playback is bit for bit what it is with them.
    let mut seen = std::collections::BTreeSet::new();
    let simulated = projected.len();
    projected.retain(|irf| seen.insert((irf.entry, irf.start.iter().map(|x| x.to_bits()).collect::<Vec<u32>>())));
    report.repeated_irfs = simulated - projected.len();
    report.excitation_irfs = projected.iter().filter(|i| matches!(i.entry, Entry::Excitation(_))).count();
    report.continuation_irfs = projected.len() - report.excitation_irfs;
    // τ_c = RMS|q| / RMS|q̇| ≈ 1/ω of the dominant motion, so positions and velocities
    // weigh alike in the lookup; λ = 1/(π τ_c) halves a mismatch in about a third of
    // that motion's period, fast enough to stay on the IRF, slow enough not to pop.
    let tau_c = (sum_q2 / sum_v2.max(1e-300)).sqrt().clamp(1e-4, 1e3) as f32;
    let lambda = (1.0 / (std::f32::consts::PI * tau_c)).min(1e6);
    report.tau_c_s = tau_c;
    report.lambda_per_s = lambda;
    // The player comes to rest below a mass-RMS distance of a quarter of what the walks
    // call near rest (every vertex within rest_fraction × extent), or sooner when rest is
    // nearer than every continuation's start. Coarser, it stops motion the eye still
    // sees: at 2× (the rule before) the demo's single hits lost 60% of their squared
    // error to rest.
    let total_mass: f64 = mass.iter().sum::<f64>() / 3.0;
    let rest_tolerance = (0.25 * total_mass.sqrt() * scene.sampling.rest_fraction * sim.extent_m()) as f32;
    PortraitData {
        reduced_dim: r,
        rest_positions,
        basis: render_basis,
        sample_dt_s: (sim.dt_s() * scene.sampling.sample_every as f64) as f32,
        tau_c_s: tau_c,
        lambda_per_s: lambda,
        rest_tolerance,
        forces: rest_q.into_iter().zip(linear_transport(sim, basis, rest_u)).map(|(rest_q, transport)| ForceData { rest_q, transport }).collect(),
        excitations: scene
            .excitations
            .iter()
            .enumerate()
            .map(|(i, e)| ExcitationData {
                name: e.name.clone(),
                force: scene.force_index(i) as u32,
                duration_s: e.duration_s as f32,
                strength: scene.has_strength_families().then_some((e.family as u32, e.scale as f32)),
                mix: e.mix.as_ref().map(|m| (m.a as u32, m.b as u32, m.weight as f32)),
            })
            .collect(),
        irfs: projected,
        triangles: setup.triangles.iter().map(|t| t.map(|v| v as u32)).collect(),
        transfer: None,
        up: scene.up(),
        render: setup.asset.as_ref().map(|a| a.render_mesh().0),
        hits: Some(scene.excitations.iter().map(|e| crate::pack::hits::landing(rest, &e.impulse_at(1.0, rest, sim.masses()))).collect()),
    }
}

/// What the report says of the input: each primitive of a render asset (vertices,
/// triangles, material, attributes kept), what was left out, the up axis and gravity.
fn input_lines<S>(scene: &Scene, setup: &Setup<S>) -> Vec<String> {
    let mut lines = Vec::new();
    if let Some(asset) = &setup.asset {
        lines.push(format!("asset {}: {} primitives, {} materials", asset.path.display(), asset.primitives.len(), asset.materials.len()));
        lines.extend(asset.describe().into_iter().map(|l| format!("  {l}")));
        let (render, notes) = asset.render_mesh();
        let mut kept = vec!["POSITION".to_string()];
        kept.extend(render.normals.as_ref().map(|_| "NORMAL".to_string()));
        kept.extend(render.tangents.as_ref().map(|_| "TANGENT".to_string()));
        kept.extend((0..render.texcoords.len()).map(|s| format!("TEXCOORD_{s}")));
        kept.extend(render.colors.as_ref().map(|_| "COLOR_0".to_string()));
        lines.push(format!(
            "  kept for the portrait (where [output] does not turn them off): {}, and the {} primitives' material ranges",
            kept.join(" "),
            render.primitives.len()
        ));
        lines.extend(asset.notes.iter().chain(&notes).map(|n| format!("  left out: {n}")));
    }
    lines.push(scene.up_and_gravity());
    lines.extend(scene.up_warning());
    lines
}

/// Per force, the simulator's dynamics linearised about its rest state (displacements
/// `rest_u`) in the basis, as `LTRN` stores them; empty where it cannot linearise.
fn linear_transport<S: Simulator>(sim: &S, basis: &Basis, rest_u: &[Vec<f32>]) -> Vec<Vec<f32>> {
    rest_u
        .iter()
        .map(|u| {
            let mut at_rest = sim.clone();
            let x: Vec<DVec3> =
                sim.rest_positions().iter().zip(u.chunks_exact(3)).map(|(p, d)| *p + DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64)).collect();
            at_rest.set_state(&x, &vec![DVec3::ZERO; x.len()]).ok()?;
            at_rest.linear_dynamics(&basis.modes).map(|d| crate::transport::modal_generators(&d))
        })
        .map(Option::unwrap_or_default)
        .collect()
}

/// Position error of the basis rounded to f16, over every stored sample of every IRF:
/// (max m, RMS m, RMS relative to the RMS displacement U q).
fn basis_f16_error(data: &PortraitData) -> (f64, f64, f64) {
    let r = data.reduced_dim;
    let rounded: Vec<f64> = data.basis.iter().map(|&u| half::f16::from_f32(u).to_f32() as f64).collect();
    let (mut worst, mut err2, mut motion2, mut count) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for q in data.irfs.iter().flat_map(|irf| irf.q.chunks_exact(r)) {
        for (row, half_row) in data.basis.chunks_exact(3 * r).zip(rounded.chunks_exact(3 * r)) {
            for a in 0..3 {
                let (mut exact, mut approx) = (0.0f64, 0.0f64);
                for i in 0..r {
                    exact += row[3 * i + a] as f64 * q[i] as f64;
                    approx += half_row[3 * i + a] * q[i] as f64;
                }
                worst = worst.max((approx - exact).abs());
                err2 += (approx - exact).powi(2);
                motion2 += exact * exact;
                count += 1;
            }
        }
    }
    let n = count.max(1) as f64;
    ((worst), (err2 / n).sqrt(), (err2 / motion2.max(1e-300)).sqrt())
}

/// Largest |decoded − stored| over all trajectory values, relative to RMS q.
fn quantisation_error(data: &PortraitData, bytes: &[u8]) -> f64 {
    let aligned = AlignedBytes::new(bytes);
    let Ok(p) = Portrait::open(&aligned) else { return f64::NAN };
    let r = data.reduced_dim;
    let mut row = vec![0.0f32; r];
    let (mut worst, mut sum2, mut count) = (0.0f64, 0.0f64, 0usize);
    // The writer orders IRFs by palette entry, stably: the same order here.
    let mut order: Vec<usize> = (0..data.irfs.len()).collect();
    order.sort_by_key(|&j| data.irfs[j].entry);
    for (k, &j) in order.iter().enumerate() {
        let (k, irf) = (k as u32, &data.irfs[j]);
        for (s, want) in irf.q.chunks_exact(r).enumerate() {
            if p.sample(k, s as u32, false, &mut row) {
                for (a, b) in row.iter().zip(want) {
                    worst = worst.max((a - b).abs() as f64);
                    sum2 += (*b as f64).powi(2);
                    count += 1;
                }
            }
        }
    }
    worst / (sum2 / count.max(1) as f64).sqrt().max(1e-300)
}

impl BakeReport {
    /// The report as Markdown-ish text for the terminal and for files.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        for line in &self.input {
            let _ = writeln!(s, "{line}");
        }
        let _ = writeln!(s, "mesh: {}, {} render vertices", self.simulator, self.render_vertices);
        let _ = writeln!(
            s,
            "time: setup {:.1} s, sampling {:.1} s ({} runs simulated, {} resumed, {} steps), reduction {:.1} s, tabulation {:.1} s",
            self.seconds_setup,
            self.seconds_sampling,
            self.walks_run,
            self.walks_resumed,
            self.simulated_steps,
            self.seconds_reduction,
            self.seconds_tabulation
        );
        if self.effort_now.steps > 0 {
            let _ = writeln!(
                s,
                "sampling throughput: {:.0} steps/s; runs overlapped {:.2}x on {} threads (sum of run times {:.1} s over {:.1} s: an upper bound on the speed-up, runs sharing cores run slower); {} walks took their first hit from its run from rest instead of simulating it",
                self.effort_now.steps as f64 / self.seconds_sampling.max(1e-9),
                self.run_seconds / self.seconds_sampling.max(1e-9),
                rayon::current_num_threads(),
                self.run_seconds,
                self.seconds_sampling,
                self.openings_reused
            );
            let (e, steps) = (&self.effort_now.work, self.effort_now.steps);
            let per_step = |n: usize| n as f64 / steps.max(1) as f64;
            let _ = writeln!(
                s,
                "solver, over those steps: {:.2} Newton iterations a step, {:.2} chord steps a step (the last factor reused near the solution); {} line-search halvings, {} factorisations regularised by a diagonal shift, {} gradient fallbacks",
                per_step(e.newton_iterations),
                per_step(e.chord_steps),
                e.line_search_halvings,
                e.regularised_factorizations,
                e.gradient_fallbacks
            );
            let t = &self.effort_now.seconds;
            let part = |s: f64| format!("{s:.2} s ({:.0} %)", 100.0 * s / self.run_seconds.max(1e-9));
            let _ = writeln!(
                s,
                "solver time, over the runs' {:.2} s: assembly {}, factorisations {}, solves {}, line search {}, chord steps {}; the rest, {}, is recording and the runs' own work",
                self.run_seconds,
                part(t.assembly_s),
                part(t.factorization_s),
                part(t.solve_s),
                part(t.line_search_s),
                part(t.chord_s),
                part(self.run_seconds - t.total_s())
            );
        }
        if self.shard_only {
            let _ = writeln!(s, "shard sampled; run the bake without --shard once every shard is done to merge");
            return s;
        }
        let _ = writeln!(
            s,
            "IRFs: {} excitation, {} continuation ({} left out: they start where an earlier IRF of their entry starts, so the lookup never plays them); {} samples in contact (walks simulated this run)",
            self.excitation_irfs, self.continuation_irfs, self.repeated_irfs, self.contact_samples
        );
        let motion = self.r - self.rest_modes;
        let captured: Vec<String> = self.captured.iter().take(motion + 3).enumerate().map(|(i, c)| format!("{}: {:.5}", i + 1, c)).collect();
        let _ = writeln!(
            s,
            "reduction: r = {} ({} spanning the rest states, {} of the motion); motion energy captured by 1, 2, ... modes {}",
            self.r,
            self.rest_modes,
            motion,
            captured.join(", ")
        );
        let _ = writeln!(s, "lookup: tau_c {:.4} s, lambda {:.3} /s", self.tau_c_s, self.lambda_per_s);
        if let Some(chosen) = self.tuning.chosen() {
            let best_resolved = self.tuning.candidates.iter().find(|c| c.resolved());
            let why = match best_resolved {
                _ if chosen.resolved() => format!("{:.2} points better than the rules of thumb, +/- {:.2}", -100.0 * chosen.gain, 100.0 * chosen.gain_error),
                Some(best) => format!(
                    "the rules of thumb: tau_c {:.4} s, lambda {:.3} /s scored {:.2} points better, +/- {:.2}, but on {} scripts a regime (fewer than {}) only a gain of {:.0}% of the error replaces them",
                    best.tau_c_s,
                    best.lambda_per_s,
                    -100.0 * best.gain,
                    100.0 * best.gain_error,
                    self.tuning.per_regime,
                    crate::tune::MIN_SCRIPTS_TO_CHOOSE,
                    100.0 * crate::tune::DECISIVE_GAIN
                ),
                None => format!("the rules of thumb: no candidate better by more than {} standard errors", crate::tune::RESOLVED),
            };
            let _ = writeln!(
                s,
                "lookup tuned on held-out scripts ({why}): mean relative error {:.2}% (single {:.2}%, sparse {:.2}%, dense {:.2}%); every candidate (tau_c s, lambda /s: mean error):",
                100.0 * chosen.mean,
                100.0 * chosen.regimes[0],
                100.0 * chosen.regimes[1],
                100.0 * chosen.regimes[2]
            );
            let mut grid: Vec<&crate::tune::Candidate> = self.tuning.candidates.iter().collect();
            grid.sort_by(|a, b| a.tau_c_s.total_cmp(&b.tau_c_s).then(a.lambda_per_s.total_cmp(&b.lambda_per_s)));
            for row in grid.chunk_by(|a, b| a.tau_c_s == b.tau_c_s) {
                let cells: Vec<String> = row.iter().map(|c| format!("{:.3}: {:.2}%", c.lambda_per_s, 100.0 * c.mean)).collect();
                let _ = writeln!(s, "  tau_c {:.4}: {}", row[0].tau_c_s, cells.join(", "));
            }
        }
        for (e, err) in &self.quantisation {
            let _ = writeln!(s, "quantisation {e:?}: max error {:.2e} of RMS q", err);
        }
        let (max, rms, relative) = self.basis_f16;
        let _ = writeln!(s, "basis in f16: position error max {max:.2e} m, RMS {rms:.2e} m ({:.3}% of the RMS motion)", 100.0 * relative);
        if self.from_rest.is_empty() {
            let _ = writeln!(s, "from rest: not recorded ([sampling] from_rest = false): only walks' first hits start from rest");
        } else {
            let pairs: Vec<String> = self.from_rest.iter().map(|(e, k)| format!("{e} at rest under {k}")).collect();
            let _ = writeln!(s, "from rest: {} (excitation, force) pairs covered: {}", pairs.len(), pairs.join(", "));
        }
        for c in &self.tuning.coverage {
            let _ = writeln!(
                s,
                "coverage {} in {} ({} hits of the tuning scripts): state at the hit to the nearest IRF start, mean {:.3}, max {:.3} (of RMS start)",
                c.excitation,
                c.regime.name(),
                c.hits,
                c.mean,
                c.max
            );
        }
        if let Some(t) = &self.transfer {
            let _ = writeln!(s, "{}", t.line());
        }
        let sections: Vec<String> = self.sections.iter().map(|(t, b)| format!("{t} {b}")).collect();
        let _ = writeln!(s, "portrait: {} bytes ({})", self.portrait_bytes, sections.join(", "));
        s
    }
}
