//! The bake pipeline: scene → rest states → sampled phase portrait → mass-PCA basis →
//! tabulated, quantised IRFs → portrait blob, with a report of what each stage cost.

mod report;
mod tabulate;
mod variants;

pub use report::BakeReport;
pub use variants::{budget_steps, standard_variants, variants, Sweep, Variant};

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use quaver::sections::{bounds, normal_basis, triangles};
use quaver::{Encoding, Portrait};
use rayon::prelude::*;

use report::{basis_f16_error, input_lines, quantisation_error};
use tabulate::tabulate;

use crate::aligned::AlignedBytes;
use crate::error::{Error, Result};
use crate::pack::{self, Choice, Entry, PackOptions};
use crate::progress::{bar, spinner};
use crate::reduce::{mass_pca, with_rest, Basis, Snapshots, Visit};
use crate::sample::{library_runs, Checkpoints, Effort, Opening, Run, Sampler};
use crate::scene::{Scene, Setup};
use crate::sim::Simulator;
use crate::transfer::TransferSpec;

/// How to run a bake.
#[derive(Clone, Copy, Debug, Default)]
pub struct BakeOptions {
    /// Run only walks w with w % n == i, checkpoint them, and stop (`--shard i/n`).
    pub shard: Option<(usize, usize)>,
    pub quiet: bool,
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
    /// A hit from rest's own IRF is the group of its run's place in `runs`.
    fn for_each(&self, visit: Visit<'_>) {
        let mut s = 0;
        let mut motion = vec![0.0f32; self.dimension];
        for (place, &run) in self.runs.iter().enumerate() {
            for irf in self.checkpoints.load(run).map(|(irfs, _)| irfs).unwrap_or_default() {
                let force = match irf.entry {
                    Entry::Excitation(e) => self.excitation_force[e as usize],
                    Entry::Continuation(k) => k as usize,
                };
                let group = (matches!(run, Run::FromRest { .. }) && matches!(irf.entry, Entry::Excitation(_))).then_some(place);
                for u in irf.u.chunks_exact(self.dimension) {
                    motion.iter_mut().zip(u).zip(&self.rest_u[force]).for_each(|((m, x), r)| *m = x - r);
                    visit(s, group, &motion);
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

/// The whole bake's time left, from sampling's: the tuning's held-out scripts take their
/// steps at the rate sampling's steps go so far (both run on every core); the stages
/// that simulate nothing are named, not timed.
fn whole_bake_forecast(scene: &Scene, dt_s: f64, transfer: bool, steps: Arc<AtomicU64>) -> crate::progress::Forecast {
    let tuning_steps = crate::tune::tuning_steps(scene, dt_s);
    let rest = if transfer { "reduction, tabulation and the transfer" } else { "reduction and tabulation" };
    let started = Instant::now();
    Box::new(move |sampling_left_s| {
        let done = steps.load(Ordering::Relaxed);
        (done > 0).then(|| {
            let tuning_s = tuning_steps as f64 * started.elapsed().as_secs_f64() / done as f64;
            format!(
                "the whole bake about {} more ({tuning_steps} tuning steps at this rate) besides {rest}",
                crate::progress::duration(sampling_left_s + tuning_s)
            )
        })
    })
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
    let steps = Arc::new(AtomicU64::new(0));
    let sampler = Sampler { scene, simulator: sim, excitation_force: &stage.setup.excitation_force, rest_states, steps: &steps };
    let all = runs(scene, &stage.setup, scene.sampling.walks);
    let mine: Vec<Run> = all.iter().enumerate().filter(|(i, _)| options.shard.is_none_or(|(s, n)| i % n == s)).map(|(_, &run)| run).collect();
    let hits_of = |run: &Run| match run {
        Run::FromRest { .. } => 1,
        Run::Walk(_) => scene.sampling.hits_per_walk as u64,
    };
    let progress = bar(options.quiet, mine.iter().map(hits_of).sum(), "sampling");
    let with_transfer = scene.output.pack_options(scene.output.encoding()).choice(quaver::sections::transfer::TAG) != Choice::Off;
    if options.shard.is_none() {
        progress.set_forecast(whole_bake_forecast(scene, sim.dt_s(), with_transfer, Arc::clone(&steps)));
    }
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
    report.rank_choice = basis.choice;
    report.rest_modes = basis.rest_modes;
    report.seconds_reduction = t2.elapsed().as_secs_f64();

    // Tabulation.
    let t3 = Instant::now();
    let spin = spinner(options.quiet, "tabulation: every IRF projected, each force linearised");
    let mut data = tabulate(scene, &stage.setup, &basis, mass, &checkpoints, &all, rest_u, &mut report);
    spin.finish_and_clear();
    let options_for = |encoding| scene.output.pack_options(encoding);
    report.tuning = crate::tune::tune_lookup(
        scene,
        &stage.setup,
        &mut data,
        &options_for(scene.output.encoding()),
        scene.sampling.tuning_scripts,
        &basis,
        mass,
        options.quiet,
    )?;
    report.tau_c_s = data.tau_c_s;
    report.lambda_per_s = data.lambda_per_s;
    if with_transfer {
        let casting = bar(options.quiet, scene.transfer.states as u64, "transfer: ray casts at states across the library");
        let trial = [triangles::TAG, bounds::TAG, normal_basis::TAG].into_iter().fold(options_for(scene.output.encoding()), PackOptions::without);
        let played = played_states(scene, &AlignedBytes::new(&pack::write(&data, &trial)?), &scene.transfer)?;
        let (transfer, transfer_report) = crate::transfer::bake_transfer(&data, &played, &scene.obstacle_shapes(), &scene.transfer, &|| casting.inc(1))
            .ok_or_else(|| Error::Setup("output.transfer: the render mesh has no triangles to cast rays against".into()))?;
        casting.finish_and_clear();
        data.transfer = Some(transfer);
        report.transfer = Some(transfer_report);
    }
    let spin = spinner(options.quiet, "packing: trial packs in each encoding");
    for encoding in [Encoding::F32, Encoding::F16, Encoding::Fixed16] {
        // The report reads only the trajectories: skip the renderer sections (bounds
        // reconstruct every vertex of every sample) in these three trial packs.
        spin.set_message(format!("packing: trial pack in {encoding:?}"));
        let trial =
            [triangles::TAG, bounds::TAG, normal_basis::TAG, quaver::sections::transfer::TAG].into_iter().fold(options_for(encoding), PackOptions::without);
        let bytes = pack::write(&data, &trial)?;
        report.quantisation.push((encoding, quantisation_error(&data, &bytes)));
    }
    report.basis_f16 = basis_f16_error(&data);
    spin.set_message("packing: the portrait");
    let bytes = pack::write(&data, &options_for(scene.output.encoding()))?;
    spin.finish_and_clear();
    report.sections = pack::section_table(&bytes).into_iter().map(|(tag, _, _, size)| (tag, size)).collect();
    report.portrait_bytes = bytes.len();
    let tmp = output.with_extension("qvp.tmp");
    std::fs::write(&tmp, &bytes).and_then(|_| std::fs::rename(&tmp, output)).map_err(|e| Error::io(output, e))?;
    report.seconds_tabulation = t3.elapsed().as_secs_f64();
    Ok(report)
}

/// The reduced states the player shows on `spec.played_scripts` scripts per regime
/// (every other frame), played through `portrait_bytes`: where the transfer's fit must
/// be good, handed to it with the library's states.
fn played_states(scene: &Scene, portrait_bytes: &[u8], spec: &TransferSpec) -> Result<Vec<Vec<f32>>> {
    let portrait = Portrait::open(portrait_bytes).map_err(|s| Error::player("portrait", s))?;
    let dt = portrait.meta().sample_dt_s;
    let seed = scene.sampling.seed ^ 0x0CC1_0000_0000_0000;
    let mut scripts = crate::eval::scripts(scene, dt as f64, spec.played_scripts, seed);
    if scene.has_strength_families() {
        scripts.extend(crate::eval::strength_scripts(scene, dt as f64, spec.played_scripts, seed, crate::eval::StrengthDraw::Inside));
    }
    let mut states = Vec::new();
    for script in &scripts {
        crate::eval::play(portrait, script, dt, |f, player| {
            if f % 2 == 0 {
                states.push(player.reduced_state().to_vec());
            }
            Ok(())
        })?;
    }
    Ok(states)
}
