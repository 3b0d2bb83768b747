//! A small analytic phase portrait, for tests, benchmarks and fuzzing seeds: r uncoupled
//! damped oscillators (exact solutions, no simulator), a random basis, two forces and a
//! few velocity-kick excitations, with continuation chains until near rest.

use crate::pack::{Entry, ExcitationData, ForceData, IrfData, PortraitData};
pub use crate::rng::SplitMix;
pub use crate::sim::oscillators::Oscillators;

/// Shape of a synthetic portrait.
#[derive(Clone, Copy, Debug)]
pub struct SyntheticSpec {
    pub vertices: usize,
    pub reduced_dim: usize,
    pub excitations: usize,
    /// IRFs per excitation (start states drawn along random trajectories).
    pub irfs_per_excitation: usize,
    /// Samples per excitation IRF (continuations use the same length).
    pub samples: usize,
    pub sample_dt_s: f32,
    pub seed: u64,
    /// Extra strengths excitation 0 is baked at (a `STRN` family appended after the
    /// others, each with excitation 0's kick scaled); empty = none.
    pub strengths: &'static [f64],
    /// Weights w at which hits between excitations 0 and 2 (both under force 0) are
    /// baked, (1 − w) kick₀ + w kick₂ (`MIXW` levels appended after the strengths').
    pub mixes: &'static [f64],
    /// A render asset of two primitives (the vertices' halves, each its own strip of
    /// triangles, materials "skin" and "cap"), two UV sets, normals, tangents and
    /// colours, +Y up: the v1.9 sections.
    pub render: bool,
}

impl Default for SyntheticSpec {
    fn default() -> Self {
        Self {
            vertices: 40,
            reduced_dim: 6,
            excitations: 3,
            irfs_per_excitation: 8,
            samples: 31,
            sample_dt_s: 1.0 / 60.0,
            seed: 1,
            strengths: &[],
            mixes: &[],
            render: false,
        }
    }
}

/// The oscillators' exact dynamics as `LTRN` stores them (q is already modal: V = I).
pub fn transport_of(oscillators: &Oscillators) -> Vec<f32> {
    let r = oscillators.omega.len();
    let mut out = Vec::with_capacity(r * (4 + r));
    for (i, w) in oscillators.omega.iter().enumerate() {
        let s = crate::transport::generator(w * w, 2.0 * oscillators.zeta * w, crate::sim::Integrator::Exact);
        out.extend([s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]].map(|x| x as f32));
        out.extend((0..r).map(|a| if a == i { 1.0 } else { 0.0 }));
    }
    out
}

/// The synthetic system behind a portrait, so tests can compare playback to the truth.
pub struct SyntheticSystem {
    pub oscillators: Oscillators,
    /// Velocity kick of each excitation (r values).
    pub kicks: Vec<Vec<f64>>,
    /// Force each excitation switches to.
    pub excitation_force: Vec<u32>,
    /// Rest state of each force (r values).
    pub rest: Vec<Vec<f64>>,
}

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

/// Builds a portrait and the system it tabulates.
pub fn synthetic(spec: &SyntheticSpec) -> (PortraitData, SyntheticSystem) {
    let mut rng = SplitMix(spec.seed);
    let r = spec.reduced_dim;
    let oscillators = Oscillators { omega: (0..r).map(|i| 6.0 + 5.0 * i as f64).collect(), zeta: 0.15 };
    let rest: Vec<Vec<f64>> = vec![vec![0.0; r], (0..r).map(|i| 0.3 / (1.0 + i as f64)).collect()];
    let mut kicks: Vec<Vec<f64>> = (0..spec.excitations).map(|_| (0..r).map(|_| rng.range(-2.0, 2.0)).collect()).collect();
    let mut excitation_force: Vec<u32> = (0..spec.excitations).map(|e| (e % 2) as u32).collect();
    for &s in spec.strengths {
        kicks.push(kicks[0].iter().map(|k| k * s).collect());
        excitation_force.push(excitation_force[0]);
    }
    assert!(spec.mixes.is_empty() || spec.excitations >= 3, "mix levels mix excitations 0 and 2");
    for &w in spec.mixes {
        kicks.push(kicks[0].iter().zip(&kicks[2]).map(|(a, b)| (1.0 - w) * a + w * b).collect());
        excitation_force.push(excitation_force[0]);
    }
    let entries = kicks.len();
    let system = SyntheticSystem { oscillators, kicks, excitation_force, rest };

    let dt = spec.sample_dt_s as f64;
    let duration = dt * (spec.samples - 1) as f64;
    let record = |q0: &[f64], v0: &[f64], kick: &[f64], force: usize| -> (Vec<f32>, Vec<f32>, Vec<f64>, Vec<f64>) {
        let v_after: Vec<f64> = v0.iter().zip(kick).map(|(v, k)| v + k).collect();
        let (mut q, mut v) = (Vec::new(), Vec::new());
        for s in 0..spec.samples {
            let (qs, vs) = system.oscillators.evolve(q0, &v_after, &system.rest[force], s as f64 * dt);
            q.extend(f32s(&qs));
            v.extend(f32s(&vs));
        }
        let (qe, ve) = system.oscillators.evolve(q0, &v_after, &system.rest[force], duration);
        (q, v, qe, ve)
    };

    let mut irfs = Vec::new();
    let zero = vec![0.0; r];
    for e in 0..entries {
        let force = system.excitation_force[e] as usize;
        for n in 0..spec.irfs_per_excitation {
            // Start states: rest of force 0 first, then random states along the flow.
            let (q0, v0) = if n == 0 {
                (zero.clone(), zero.clone())
            } else {
                let q: Vec<f64> = (0..r).map(|_| rng.range(-0.3, 0.3)).collect();
                let v: Vec<f64> = (0..r).map(|_| rng.range(-1.5, 1.5)).collect();
                (q, v)
            };
            let (q, qdot, mut qe, mut ve) = record(&q0, &v0, &system.kicks[e], force);
            let start = f32s(&q0).into_iter().chain(f32s(&v0)).collect();
            irfs.push(IrfData { entry: Entry::Excitation(e as u32), start, q, qdot });
            // Continuation chain until near rest.
            for _ in 0..40 {
                let dist: f64 = qe.iter().zip(&system.rest[force]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() + ve.iter().map(|v| v * v * 0.01).sum::<f64>();
                if dist.sqrt() < 1e-3 {
                    break;
                }
                let (q, qdot, qn, vn) = record(&qe, &ve, &zero, force);
                let start = f32s(&qe).into_iter().chain(f32s(&ve)).collect();
                irfs.push(IrfData { entry: Entry::Continuation(force as u32), start, q, qdot });
                qe = qn;
                ve = vn;
            }
        }
    }

    let basis: Vec<f32> = (0..spec.vertices * r * 3).map(|_| rng.range(-0.1, 0.1) as f32).collect();
    let rest_positions: Vec<f32> = (0..spec.vertices).flat_map(|v| [v as f32 * 0.05, 0.0, 0.0]).collect();
    let names = ["poke", "push", "tap", "slap", "shove", "nudge"];
    let transfer = synthetic_transfer(&mut rng, spec.vertices, r, &system.rest[0]);
    let mut data = PortraitData {
        reduced_dim: r,
        rest_positions,
        basis,
        sample_dt_s: spec.sample_dt_s,
        tau_c_s: 0.1,
        lambda_per_s: 8.0,
        rest_tolerance: 1e-3,
        forces: system.rest.iter().map(|c| ForceData { rest_q: f32s(c), transport: transport_of(&system.oscillators) }).collect(),
        excitations: (0..entries)
            .map(|e| ExcitationData {
                name: match e.checked_sub(spec.excitations) {
                    None => format!("{}{}", names[e % names.len()], e / names.len()),
                    Some(level) if level < spec.strengths.len() => format!("{}0@{}", names[0], spec.strengths[level]),
                    Some(level) => format!("{}0+{}0@{}", names[0], names[2], spec.mixes[level - spec.strengths.len()]),
                },
                force: system.excitation_force[e],
                duration_s: duration as f32,
                strength: match e.checked_sub(spec.excitations) {
                    _ if spec.strengths.is_empty() => None,
                    Some(level) if level < spec.strengths.len() => Some((0, spec.strengths[level] as f32)),
                    _ => Some((e as u32, 1.0)),
                },
                mix: e.checked_sub(spec.excitations + spec.strengths.len()).map(|level| (0, 2, spec.mixes[level] as f32)),
            })
            .collect(),
        irfs,
        // A strip along the line of vertices: flat at rest, folded by any motion.
        triangles: (0..spec.vertices.saturating_sub(2) as u32).map(|v| if v % 2 == 0 { [v, v + 1, v + 2] } else { [v + 1, v, v + 2] }).collect(),
        transfer: Some(transfer),
        up: quaver::sections::meta::UpAxis::PosZ,
        render: None,
        hits: None,
    };
    data.hits = Some(synthetic_landings(&data));
    if spec.render {
        synthetic_render(&mut data, &mut rng);
    }
    (data, system)
}

/// Made-up landings: declared excitation e strikes around (0.1 e, 0, 0) with radius 0.25
/// along axis e mod 3 (+x, +y, +z), 2 N·s at strength 1; a strength level lands as its
/// family's head, a mix level between its two ends.
fn synthetic_landings(data: &PortraitData) -> Vec<quaver::sections::hits::Landing> {
    use quaver::sections::hits::Landing;
    let head = |e: usize| {
        let mut direction = [0.0f32; 3];
        direction[e % 3] = 1.0;
        Landing { center: [0.1 * e as f32, 0.0, 0.0], radius_m: 0.25, direction, momentum_n_s: 2.0 }
    };
    data.excitations
        .iter()
        .enumerate()
        .map(|(e, x)| match (x.mix, x.strength) {
            (Some((a, b, w)), _) => {
                let (la, lb) = (head(a as usize), head(b as usize));
                let total: [f32; 3] = std::array::from_fn(|k| (1.0 - w) * la.direction[k] * la.momentum_n_s + w * lb.direction[k] * lb.momentum_n_s);
                let momentum = total.iter().map(|t| t * t).sum::<f32>().sqrt();
                Landing {
                    center: std::array::from_fn(|k| (1.0 - w) * la.center[k] + w * lb.center[k]),
                    radius_m: 0.25,
                    direction: total.map(|t| t / momentum),
                    momentum_n_s: momentum,
                }
            }
            (None, Some((family, _))) => head(family as usize),
            (None, None) => head(e),
        })
        .collect()
}

/// Makes `data`'s render mesh two primitives, each a strip over its half of the
/// vertices, with made-up attributes of the right kinds.
fn synthetic_render(data: &mut PortraitData, rng: &mut SplitMix) {
    use crate::pack::render::{PrimitiveRange, RenderMesh};
    let v = (data.rest_positions.len() / 3) as u32;
    let h = v / 2;
    let strip = |from: u32, to: u32| (from..to.saturating_sub(2)).map(move |i| if (i - from) % 2 == 0 { [i, i + 1, i + 2] } else { [i + 1, i, i + 2] });
    data.triangles = strip(0, h).chain(strip(h, v)).collect();
    let first_half = h.saturating_sub(2);
    let unit = |rng: &mut SplitMix| {
        let (z, a) = (rng.range(-1.0, 1.0), rng.range(0.0, std::f64::consts::TAU));
        let s = (1.0 - z * z).sqrt();
        [(s * a.cos()) as f32, (s * a.sin()) as f32, z as f32]
    };
    let unit = |rng: &mut SplitMix| {
        let n = unit(rng);
        let l = n.iter().map(|x| x * x).sum::<f32>().sqrt();
        n.map(|x| x / l)
    };
    data.render = Some(RenderMesh {
        primitives: vec![
            PrimitiveRange { first_triangle: 0, triangle_count: first_half, first_vertex: 0, vertex_count: h, material: Some(0) },
            PrimitiveRange {
                first_triangle: first_half,
                triangle_count: data.triangles.len() as u32 - first_half,
                first_vertex: h,
                vertex_count: v - h,
                material: Some(1),
            },
        ],
        material_names: vec!["skin".into(), "cap".into()],
        normals: Some((0..v).map(|_| unit(rng)).collect()),
        tangents: Some(
            (0..v)
                .map(|i| {
                    let t = unit(rng);
                    [t[0], t[1], t[2], if i % 3 == 0 { -1.0 } else { 1.0 }]
                })
                .collect(),
        ),
        texcoords: (0..2).map(|set| (0..v).map(|i| [i as f32 / v as f32, 0.25 + 0.5 * set as f32]).collect()).collect(),
        colors: Some((0..v).map(|i| [1.0, 0.5, i as f32 / v as f32, 1.0]).collect()),
    });
    data.up = quaver::sections::meta::UpAxis::PosY;
}

/// A made-up `XFER` (AO and bent normals, rank 2, quadratic map for r ≤ 8): arbitrary
/// numbers with the right shape, for format and player tests (the real one is ray-cast,
/// `crate::transfer`).
fn synthetic_transfer(rng: &mut SplitMix, vertices: usize, r: usize, q0: &[f64]) -> crate::transfer::TransferData {
    let (channels, rank, order) = (4, 2, if r <= 8 { 2 } else { 1 });
    let features = crate::transfer::feature_count(r, order);
    let rest = (0..channels * vertices).map(|i| if i < vertices { rng.range(0.3, 1.0) } else { rng.range(-1.0, 1.0) } as f32).collect();
    let basis = (0..channels * rank * vertices).map(|_| rng.range(-0.2, 0.2) as f32).collect();
    let map = (0..rank * features).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    crate::transfer::TransferData { channels, rank, order, q0: f32s(q0), rest, basis, map }
}

/// Shape of a synthetic library of many IRFs along random walks.
#[derive(Clone, Copy, Debug)]
pub struct WalkLibrarySpec {
    pub reduced_dim: usize,
    pub excitations: usize,
    /// Excitation IRFs in all (the walks' hits); continuations are not recorded.
    pub irfs: usize,
    pub hits_per_walk: usize,
    pub samples: usize,
    pub sample_dt_s: f32,
    pub seed: u64,
}

impl Default for WalkLibrarySpec {
    fn default() -> Self {
        Self { reduced_dim: 32, excitations: 1, irfs: 16_384, hits_per_walk: 8, samples: 8, sample_dt_s: 1.0 / 30.0, seed: 5 }
    }
}

/// A library shaped like a bake's: walks from rest through random hits of the analytic
/// oscillators, each next hit at a random moment of the previous IRF, so start states lie
/// along trajectories (and every walk's first start is the rest state: exact ties).
/// Modes are damped faster the higher they are, as PCA coordinates' motion is. The IRFs
/// are as long as `samples`, each with one continuation so every force has one.
pub fn walk_library(spec: &WalkLibrarySpec) -> (PortraitData, SyntheticSystem) {
    let mut rng = SplitMix(spec.seed);
    let r = spec.reduced_dim;
    let oscillators = Oscillators { omega: (0..r).map(|i| 4.0 + 3.0 * i as f64).collect(), zeta: 0.2 };
    let rest = vec![vec![0.0; r]];
    let kicks: Vec<Vec<f64>> = (0..spec.excitations).map(|_| (0..r).map(|i| rng.range(-1.0, 1.0) / (1.0 + i as f64)).collect()).collect();
    let system = SyntheticSystem { oscillators, kicks, excitation_force: vec![0; spec.excitations], rest };
    let dt = spec.sample_dt_s as f64;
    let duration = dt * (spec.samples - 1) as f64;
    let zero = vec![0.0; r];
    let mut irfs = Vec::with_capacity(spec.irfs + 1);
    let (mut q0, mut v0) = (zero.clone(), zero.clone());
    for n in 0..spec.irfs {
        if n % spec.hits_per_walk.max(1) == 0 {
            (q0, v0) = (zero.clone(), zero.clone());
        }
        let e = (rng.next_u64() % spec.excitations as u64) as usize;
        let v_after: Vec<f64> = v0.iter().zip(&system.kicks[e]).map(|(v, k)| v + k).collect();
        let (mut q, mut qdot) = (Vec::new(), Vec::new());
        for s in 0..spec.samples {
            let (qs, vs) = system.oscillators.evolve(&q0, &v_after, &zero, s as f64 * dt);
            q.extend(f32s(&qs));
            qdot.extend(f32s(&vs));
        }
        irfs.push(IrfData { entry: Entry::Excitation(e as u32), start: f32s(&q0).into_iter().chain(f32s(&v0)).collect(), q, qdot });
        // The next hit lands at a random moment of this one.
        (q0, v0) = system.oscillators.evolve(&q0, &v_after, &zero, rng.range(0.05, 1.0) * duration);
    }
    let (q, qdot): (Vec<f32>, Vec<f32>) = (vec![0.0; 2 * r], vec![0.0; 2 * r]);
    irfs.push(IrfData { entry: Entry::Continuation(0), start: vec![0.0; 2 * r], q, qdot });
    let vertices = 8;
    let data = PortraitData {
        reduced_dim: r,
        rest_positions: (0..vertices).flat_map(|v| [v as f32 * 0.05, 0.0, 0.0]).collect(),
        basis: (0..vertices * r * 3).map(|_| rng.range(-0.1, 0.1) as f32).collect(),
        sample_dt_s: spec.sample_dt_s,
        tau_c_s: 0.1,
        lambda_per_s: 8.0,
        rest_tolerance: 1e-3,
        forces: vec![ForceData { rest_q: vec![0.0; r], transport: Vec::new() }],
        excitations: (0..spec.excitations)
            .map(|e| ExcitationData { name: format!("hit{e}"), force: 0, duration_s: duration as f32, strength: None, mix: None })
            .collect(),
        irfs,
        triangles: Vec::new(),
        transfer: None,
        up: quaver::sections::meta::UpAxis::PosZ,
        render: None,
        hits: None,
    };
    (data, system)
}

/// Two triangles per cell of a square grid over the first w² vertices (w = ⌊√vertices⌋):
/// a render mesh for benchmarks of normals.
pub fn grid_triangles(vertices: usize) -> Vec<[u32; 3]> {
    let w = (vertices as f64).sqrt() as u32;
    let at = |i: u32, j: u32| i * w + j;
    (0..w.saturating_sub(1))
        .flat_map(|i| (0..w - 1).flat_map(move |j| [[at(i, j), at(i + 1, j), at(i, j + 1)], [at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]]))
        .collect()
}
