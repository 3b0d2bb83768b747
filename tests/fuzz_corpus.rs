//! Replays the committed fuzz corpus (fuzz/corpus/portrait_open/) through the fuzz
//! harness, so every input the fuzzer found interesting stays a regression test.

#[path = "support/fuzz_harness.rs"]
mod fuzz_harness;

#[test]
fn committed_fuzz_corpus_replays_cleanly() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus/portrait_open");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).expect("fuzz corpus directory") {
        let bytes = std::fs::read(entry.unwrap().path()).unwrap();
        fuzz_harness::run_case(&bytes);
        count += 1;
    }
    assert!(count >= 4, "corpus has only {count} inputs");
}

/// The seeds: valid portraits of each encoding with call scripts, with no optional
/// section, with every one, and with each one alone (the writers of `pack::OPTIONAL`, so
/// a new section gets its seed), written by `QUAVER_BLESS=1 cargo test --test
/// fuzz_corpus` (the fuzzer adds its own finds).
#[test]
fn seeds_are_valid_portraits_that_play() {
    use quaver_bake::pack::{self, PackOptions, OPTIONAL};
    use quaver_bake::synthetic::{synthetic, SyntheticSpec};
    // Excitation 0 also at strength 0.5 (a `STRN` family) and mixed with excitation 2 at
    // weight 0.5 (a `MIXW` level), so the `strengths` and `mixes` seeds have one.
    let spec = SyntheticSpec {
        vertices: 6,
        reduced_dim: 2,
        excitations: 3,
        irfs_per_excitation: 2,
        samples: 4,
        strengths: &[0.5],
        mixes: &[0.5],
        ..Default::default()
    };
    let (data, _) = synthetic(&spec);
    // The render asset's sections (v1.9) need data with a render mesh; its writers' seeds
    // use it, with the triangles `MATL` ranges over.
    let (render, _) = synthetic(&SyntheticSpec { render: true, ..spec });
    let render_tags = [
        quaver::sections::materials::TAG,
        quaver::sections::attributes::NORMALS_TAG,
        quaver::sections::attributes::TANGENTS_TAG,
        quaver::sections::attributes::TEXCOORDS_TAG,
        quaver::sections::attributes::COLORS_TAG,
    ];
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus/portrait_open");
    let mut variants = vec![
        ("none".to_string(), PackOptions::none(), &data),
        ("all".to_string(), PackOptions::all(), &data),
        ("render-all".to_string(), PackOptions::all(), &render),
    ];
    for w in &OPTIONAL {
        let with = PackOptions::none().with(w.tag);
        variants.push(match render_tags.contains(&w.tag) {
            true => (w.key.to_string(), with.with(quaver::sections::triangles::TAG), &render),
            false => (w.key.to_string(), with, &data),
        });
    }
    variants.push(("blocked".into(), PackOptions::all().with_basis(pack::BasisLayout::Blocked), &data));
    variants.push(("blocked-f16".into(), PackOptions::all().with_basis(pack::BasisLayout::BlockedF16), &data));
    for encoding in [quaver::Encoding::F32, quaver::Encoding::F16, quaver::Encoding::Fixed16] {
        for (label, options, data) in &variants {
            let portrait = pack::write(data, &options.clone().with_encoding(encoding)).unwrap();
            let script = [
                0u8, 0, 1, 40, 3, 2, 0, 1, 1, 200, 2, 3, 4, 0, 10, 48, 1, 30, 10, 1, 1, 255, 12, 66, 1, 20, 12, 7, 6, 3, 6, 7, 9, 1, 9, 7, 9, 13, 9, 2, 9, 3,
                9, 4, 9, 5, 5, 0,
            ];
            let mut case = vec![1u8, script.len() as u8];
            case.extend_from_slice(&script);
            case.extend_from_slice(&portrait);
            fuzz_harness::run_case(&case);
            let path = format!("{dir}/seed-{encoding:?}-{label}");
            if std::env::var_os("QUAVER_BLESS").is_some() {
                std::fs::create_dir_all(dir).unwrap();
                std::fs::write(&path, &case).unwrap();
            }
        }
    }
}
