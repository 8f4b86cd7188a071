//! Outcome counts and time per episode of the QD evaluation on a fixed set of random genomes
//! of a bundled object: the check to rerun before trusting a change of the physics settings
//! (same poses, before and after).
//!
//! `cargo run -p tagrasp-pipeline --example qd_probe -- knife 300`. Overrides, for trying
//! settings without editing code: `PROBE_HZ` (steps per second), `PROBE_SUB` (substeps),
//! `PROBE_SHAKE_HZ` and `PROBE_SHAKE_SUB` (the same for the lift and shake),
//! `PROBE_STAB` (relaxation passes per substep), `PROBE_PGS` (velocity passes per substep),
//! `PROBE_CONFIRM` (substeps factor of the confirming run of dropped grasps, 1: none),
//! `PROBE_RECHECK` (the factors of the runs that recheck a confirmed drop, comma-separated; empty:
//! none),
//! `PROBE_FBIAS` (0 or 1: friction in the
//! position-correcting pass), `PROBE_CLUSTER` (0 or 1: contact clustering), `PROBE_TIGHT` (0
//! or 1: fingers meet only the triangles that can touch them), `PROBE_HULL` (0 or 1: the fingers as
//! their Franka hulls, not boxes), `PROBE_CHZ` (contact
//! stiffness, Hz), `PROBE_PRED` (prediction distance, m), `PROBE_RECYCLE` (contact recycle
//! distance, m), `PROBE_ERR` (collision mesh accuracy, m), `PROBE_TABLE=1` (the object on a
//! table), `PROBE_SHAKE` (scale of the shake periods), `PROBE_XMAX` (only poses with the TCP at
//! x <= this, m), `PROBE_LANES` (run the episodes that many side by side in one world, as the
//! search does), `PROBE_CHUNK` (with `PROBE_LANES`: a world for each chunk of that many
//! genomes, as the search splits its batches), `PROBE_ONLY` (only the genome of that number),
//! `PROBE_GENOME` (`pose`: QD-Grasp-6DoF's plain 6-DoF genome instead of the contact one),
//! `PROBE_DUMP` (a file to write each genome's number, outcome and slip in metres to, one line
//! each, for comparing two settings genome by genome), `PROBE_POSES` (a file to write the object,
//! its mass and friction, then each genome's number, outcome and `object_from_hand` pose to,
//! for `scripts/pybullet_replay.py`), `PROBE_ARCHIVE` (an archive file of the object: its grasps
//! in place of random genomes, to see which still pass the pre-checks and hold), `PROBE_MESH` (the
//! mesh of an object that is not bundled).

use nalgebra::Isometry3;
use rand::SeedableRng as _;
use std::collections::BTreeMap;
use std::time::Instant;
use tagrasp_pipeline::catalogue::resolve_object;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::qd::{
    COLLISION_MESH_ERROR, EpisodeSpec, GraspOutcome, ObjectModel, QdConfig, decode_genome,
    evaluate_grasp, random_genome, simulate_chunks,
};

fn env(key: &str) -> Option<f32> {
    std::env::var(key).ok().and_then(|v| v.parse().ok())
}

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "mug".to_owned());
    let n: usize = args.next().and_then(|v| v.parse().ok()).unwrap_or(300);
    let mesh = std::env::var_os("PROBE_MESH").map(std::path::PathBuf::from);
    let object = match resolve_object(&name, mesh.as_deref(), &LoadOptions::default()) {
        Ok(object) => object,
        Err(e) => {
            eprintln!("{name}: {e}");
            std::process::exit(1);
        }
    };
    let mut cfg = QdConfig::default();
    if let Ok(genome) = std::env::var("PROBE_GENOME") {
        cfg.genome = genome.parse().unwrap_or_else(|e| {
            eprintln!("PROBE_GENOME: {e}");
            std::process::exit(1);
        });
    }
    if let Some(v) = env("PROBE_CLUSTER") {
        cfg.physics.contact_clustering = v != 0.0;
    }
    if let Some(v) = env("PROBE_TIGHT") {
        cfg.physics.tight_finger_triangles = v != 0.0;
    }
    if let Some(v) = env("PROBE_HULL") {
        cfg.physics.finger_hulls = v != 0.0;
    }
    if let Some(v) = env("PROBE_HZ") {
        cfg.physics.dt_s = 1.0 / v;
    }
    if let Some(v) = env("PROBE_SUB") {
        cfg.physics.substeps = v as usize;
    }
    if let Some(v) = env("PROBE_SHAKE_HZ") {
        cfg.physics.shake_dt_s = 1.0 / v;
    }
    if let Some(v) = env("PROBE_SHAKE_SUB") {
        cfg.physics.shake_substeps = v as usize;
    }
    if let Some(v) = env("PROBE_STAB") {
        cfg.physics.stabilization_iterations = v as usize;
    }
    if let Ok(v) = std::env::var("PROBE_RECHECK") {
        let factors: Result<Vec<usize>, _> = v
            .split(',')
            .filter(|f| !f.trim().is_empty())
            .map(|f| f.trim().parse())
            .collect();
        match factors {
            Ok(factors) => cfg.physics.recheck_drops_factors = factors,
            Err(e) => {
                eprintln!("PROBE_RECHECK {v:?}: {e}");
                std::process::exit(1);
            }
        }
    }
    if let Some(v) = env("PROBE_CONFIRM") {
        cfg.physics.confirm_drops_factor = v as usize;
    }
    if let Some(v) = env("PROBE_PGS") {
        cfg.physics.pgs_iterations = v as usize;
    }
    if let Some(v) = env("PROBE_FBIAS") {
        cfg.physics.friction_in_bias_pass = v != 0.0;
    }
    if let Some(v) = env("PROBE_CHZ") {
        cfg.physics.contact_hz = v;
    }
    if let Some(v) = env("PROBE_PRED") {
        cfg.physics.prediction_distance_m = v;
    }
    if env("PROBE_TABLE").is_some_and(|v| v != 0.0) {
        cfg.physics.table = true;
    }
    if let Some(v) = env("PROBE_RECYCLE") {
        cfg.physics.contact_recycle_distance_m = v;
    }
    if let Some(v) = env("PROBE_SHAKE") {
        cfg.physics.shake_translation_period_s *= v;
        cfg.physics.shake_rotation_period_s *= v;
    }
    let started = Instant::now();
    let error = env("PROBE_ERR").unwrap_or(COLLISION_MESH_ERROR);
    let model =
        match ObjectModel::with_collision_error(&object, cfg.physics.density_kg_per_m3, error) {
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
        model.mass_kg,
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
    // The genomes to run, numbered as drawn (PROBE_XMAX skips some, keeping the numbers).
    let (xmax, only) = (env("PROBE_XMAX"), env("PROBE_ONLY"));
    let drawn: Vec<Isometry3<f32>> = match std::env::var("PROBE_ARCHIVE") {
        Ok(path) => match tagrasp_pipeline::archive::json::read(std::path::Path::new(&path)) {
            Ok(archive) => archive.grasps.iter().map(|g| g.object_from_hand).collect(),
            Err(e) => {
                eprintln!("PROBE_ARCHIVE: {e}");
                std::process::exit(1);
            }
        },
        Err(_) => (0..n)
            .map(|_| decode_genome(&model, &cfg, &random_genome(&mut rng)))
            .collect(),
    };
    let n = drawn.len();
    let poses: Vec<(usize, Isometry3<f32>)> = drawn
        .into_iter()
        .enumerate()
        .filter(|(_, pose)| xmax.is_none_or(|xmax| pose.translation.x <= xmax))
        .filter(|(i, _)| only.is_none_or(|only| *i == only as usize))
        .collect();
    let lanes = env("PROBE_LANES").map_or(0, |v| v as usize);
    let all = Instant::now();
    // (genome, outcome, seconds): one episode at a time, each timed, or all side by side in
    // one world with PROBE_LANES (only the total is timed).
    let results: Vec<(usize, GraspOutcome, f64)> = if lanes > 0 {
        let specs: Vec<EpisodeSpec> = poses
            .iter()
            .map(|(_, pose)| EpisodeSpec::nominal(*pose, cfg.friction))
            .collect();
        // PROBE_CHUNK: a world per chunk of that many genomes, as the search splits a batch
        // (the chunks run on rayon's threads: RAYON_NUM_THREADS=1 for a figure per core).
        let chunk = env("PROBE_CHUNK").map_or(specs.len().max(1), |v| (v as usize).max(1));
        let outcomes = simulate_chunks(&model, &cfg.hand, &cfg.physics, &specs, chunk, lanes);
        let secs = all.elapsed().as_secs_f64() / poses.len().max(1) as f64;
        poses
            .iter()
            .zip(outcomes)
            .map(|((i, _), out)| (*i, out, secs))
            .collect()
    } else {
        poses
            .iter()
            .map(|(i, pose)| {
                let t = Instant::now();
                let out = evaluate_grasp(&model, &cfg.hand, &cfg.physics, pose, cfg.friction);
                (*i, out, t.elapsed().as_secs_f64())
            })
            .collect()
    };
    for (i, out, secs) in &results {
        if let Some(dump) = dump.as_mut() {
            use std::io::Write as _;
            if let Err(e) = writeln!(dump, "{i} {:?} {:.4}", out.status, out.slip_m) {
                eprintln!("PROBE_DUMP: {e}");
                std::process::exit(1);
            }
        }
        let e = counts.entry(format!("{:?}", out.status)).or_default();
        e.0 += 1;
        e.1 += u64::from(out.steps);
        e.2 += secs;
    }
    let total = all.elapsed().as_secs_f64();
    if let Ok(path) = std::env::var("PROBE_POSES") {
        let source = object.source.as_ref().map(|p| p.display().to_string());
        if let Err(e) = write_poses(&path, &name, source, &model, cfg.friction, &poses, &results) {
            eprintln!("PROBE_POSES {path}: {e}");
            std::process::exit(1);
        }
    }
    if let Some(mut dump) = dump {
        use std::io::Write as _;
        if let Err(e) = dump.flush() {
            eprintln!("PROBE_DUMP: {e}");
            std::process::exit(1);
        }
    }
    for (status, (count, steps, secs)) in &counts {
        let mean_steps = *steps as f64 / *count as f64;
        if lanes > 0 {
            println!("  {status:>10}: {count:5}  mean steps {mean_steps:6.1}");
            continue;
        }
        println!(
            "  {status:>10}: {count:5}  mean steps {mean_steps:6.1}  mean {:7.2} ms  ({:5.1} us/step)",
            secs * 1e3 / *count as f64,
            if *steps > 0 {
                secs * 1e6 / *steps as f64
            } else {
                0.0
            }
        );
    }
    let all_steps: u64 = results.iter().map(|(_, out, _)| u64::from(out.steps)).sum();
    println!(
        "  {n} genomes in {total:.2} s ({:.1} us per episode step): {:.0} evals/s on one core{}",
        total * 1e6 / all_steps.max(1) as f64,
        n as f64 / total,
        if lanes > 0 {
            format!(" ({lanes} side by side)")
        } else {
            String::new()
        }
    );
}

/// The replay file of `scripts/pybullet_replay.py`: `#` lines naming the object, its mesh file,
/// mass (kg) and friction, then `genome status x y z qx qy qz qw` (`object_from_hand`, m) per
/// genome.
fn write_poses(
    path: &str,
    name: &str,
    source: Option<String>,
    model: &ObjectModel,
    friction: f32,
    poses: &[(usize, Isometry3<f32>)],
    results: &[(usize, GraspOutcome, f64)],
) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "# object {name}")?;
    writeln!(out, "# mesh {}", source.unwrap_or_default())?;
    writeln!(out, "# mass_kg {}", model.mass_kg)?;
    writeln!(out, "# friction {friction}")?;
    for ((i, pose), (j, outcome, _)) in poses.iter().zip(results) {
        debug_assert_eq!(i, j);
        let t = pose.translation.vector;
        let q = pose.rotation.quaternion().coords;
        writeln!(
            out,
            "{i} {:?} {} {} {} {} {} {} {}",
            outcome.status, t.x, t.y, t.z, q.x, q.y, q.z, q.w
        )?;
    }
    out.flush()
}
