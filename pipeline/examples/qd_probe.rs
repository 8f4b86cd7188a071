//! Outcome counts and time per episode of the QD evaluation on a fixed set of random genomes
//! of a bundled object: the check to rerun before trusting a change of the physics settings
//! (same poses, before and after).
//!
//! `cargo run -p tagrasp-pipeline --example qd_probe -- knife 300`. Overrides, for trying
//! settings without editing code: `PROBE_HZ` (steps per second), `PROBE_SUB` (substeps),
//! `PROBE_CLUSTER` (0 or 1: contact clustering), `PROBE_CHZ` (contact stiffness, Hz), `PROBE_PRED`
//! (prediction distance, m), `PROBE_RECYCLE` (contact recycle distance, m), `PROBE_ERR` (collision
//! mesh accuracy, m), `PROBE_TABLE=1` (the object on a table), `PROBE_SHAKE` (scale of the shake
//! periods), `PROBE_XMAX` (only poses with the TCP at x <= this, m), `PROBE_DUMP` (a file to
//! write each genome's outcome to, one line each, for comparing two settings genome by genome).

use rand::SeedableRng as _;
use std::collections::BTreeMap;
use std::time::Instant;
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::qd::{
    COLLISION_MESH_ERROR, EpisodeSpec, ObjectModel, QdConfig, decode_genome, evaluate_grasp,
    random_genome, simulate_batch,
};

fn env(key: &str) -> Option<f32> {
    std::env::var(key).ok().and_then(|v| v.parse().ok())
}

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "mug".to_owned());
    let n: usize = args.next().and_then(|v| v.parse().ok()).unwrap_or(300);
    let object = match resolve_object(&name, None, &LoadOptions::default()) {
        Ok(object) => object,
        Err(e) => {
            eprintln!("{name}: {e}");
            std::process::exit(1);
        }
    };
    let mut cfg = QdConfig::default();
    if let Some(v) = env("PROBE_CLUSTER") {
        cfg.physics.contact_clustering = v != 0.0;
    }
    if let Some(v) = env("PROBE_HZ") {
        cfg.physics.dt = 1.0 / v;
    }
    if let Some(v) = env("PROBE_SUB") {
        cfg.physics.substeps = v as usize;
    }
    if let Some(v) = env("PROBE_CHZ") {
        cfg.physics.contact_hz = v;
    }
    if let Some(v) = env("PROBE_PRED") {
        cfg.physics.prediction_distance = v;
    }
    if env("PROBE_TABLE").is_some_and(|v| v != 0.0) {
        cfg.physics.table = true;
    }
    if let Some(v) = env("PROBE_RECYCLE") {
        cfg.physics.contact_recycle_distance = v;
    }
    if let Some(v) = env("PROBE_SHAKE") {
        cfg.physics.shake_translation_period_s *= v;
        cfg.physics.shake_rotation_period_s *= v;
    }
    let started = Instant::now();
    let error = env("PROBE_ERR").unwrap_or(COLLISION_MESH_ERROR);
    let model = match ObjectModel::with_collision_error(&object, cfg.physics.density, error) {
        Ok(model) => model,
        Err(e) => {
            eprintln!("{name}: {e}");
            std::process::exit(1);
        }
    };
    println!(
        "{name}: model {:.1} ms, {} collision triangles, hull of {} vertices, mass {:.3} kg ({:?})",
        started.elapsed().as_secs_f64() * 1e3,
        model.pieces,
        model
            .hull
            .as_convex_polyhedron()
            .map_or(0, |hull| hull.points().len()),
        model.mass,
        model.mass_model
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut counts: BTreeMap<String, (u64, u64, f64)> = BTreeMap::new();
    let mut dump = std::env::var("PROBE_DUMP").ok().map(|path| {
        std::io::BufWriter::new(std::fs::File::create(&path).unwrap_or_else(|e| {
            eprintln!("{path}: {e}");
            std::process::exit(1);
        }))
    });
    if let Some(lanes) = env("PROBE_LANES") {
        let specs: Vec<EpisodeSpec> = (0..n)
            .map(|_| EpisodeSpec {
                object_from_hand: decode_genome(&model, &cfg, &random_genome(&mut rng)),
                world_from_object: nalgebra::Isometry3::identity(),
                friction: cfg.friction,
            })
            .collect();
        let all = Instant::now();
        let outcomes = simulate_batch(&model, &cfg.hand, &cfg.physics, &specs, lanes as usize);
        let total = all.elapsed().as_secs_f64();
        for (i, out) in outcomes.iter().enumerate() {
            if let Some(dump) = dump.as_mut() {
                use std::io::Write as _;
                if let Err(e) = writeln!(dump, "{i} {:?}", out.status) {
                    eprintln!("PROBE_DUMP: {e}");
                    std::process::exit(1);
                }
            }
            counts.entry(format!("{:?}", out.status)).or_default().0 += 1;
        }
        if let Some(mut dump) = dump {
            use std::io::Write as _;
            if let Err(e) = dump.flush() {
                eprintln!("PROBE_DUMP: {e}");
                std::process::exit(1);
            }
        }
        for (status, (count, _, _)) in &counts {
            println!("  {status:>10}: {count:5}");
        }
        println!(
            "  {n} genomes in {total:.2} s: {:.0} evals/s on one core ({lanes} lanes)",
            n as f64 / total
        );
        return;
    }
    let all = Instant::now();
    for i in 0..n {
        let g = random_genome(&mut rng);
        let pose = decode_genome(&model, &cfg, &g);
        if env("PROBE_XMAX").is_some_and(|xmax| pose.translation.x > xmax) {
            continue;
        }
        let t = Instant::now();
        let out = evaluate_grasp(&model, &cfg.hand, &cfg.physics, &pose, cfg.friction);
        if let Some(dump) = dump.as_mut() {
            use std::io::Write as _;
            if let Err(e) = writeln!(dump, "{i} {:?}", out.status) {
                eprintln!("PROBE_DUMP: {e}");
                std::process::exit(1);
            }
        }
        let e = counts.entry(format!("{:?}", out.status)).or_default();
        e.0 += 1;
        e.1 += u64::from(out.steps);
        e.2 += t.elapsed().as_secs_f64();
    }
    let total = all.elapsed().as_secs_f64();
    if let Some(mut dump) = dump {
        use std::io::Write as _;
        if let Err(e) = dump.flush() {
            eprintln!("PROBE_DUMP: {e}");
            std::process::exit(1);
        }
    }
    for (status, (count, steps, secs)) in &counts {
        println!(
            "  {status:>10}: {count:5}  mean steps {:6.1}  mean {:7.2} ms  ({:5.1} us/step)",
            *steps as f64 / *count as f64,
            secs * 1e3 / *count as f64,
            if *steps > 0 {
                secs * 1e6 / *steps as f64
            } else {
                0.0
            }
        );
    }
    println!(
        "  {n} genomes in {total:.2} s: {:.0} evals/s on one core",
        n as f64 / total
    );
}
