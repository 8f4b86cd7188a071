//! The QD episode's solver settings are converged: a grasp the default settings call held is
//! one that many more solver substeps also hold, and the other way round; and the default's
//! collision mesh agrees with a finer one, the solver converged on both.
//!
//! A grasp's outcome is only worth something if it does not depend on the solver's numerical
//! settings. At 8 substeps (the setting before this test), the bundled knife held 115 of 400
//! random genomes where 64 substeps held 186: the pinched object kept sliding while the solver
//! had not converged. The knife, thin and light, is where this shows most.

mod qd_common;

use qd_common::bundled;
use rand::SeedableRng as _;
use rayon::prelude::*;
use tagrasp_pipeline::qd::{
    COLLISION_MESH_ERROR, EpisodeSpec, Genome, GraspStatus, MAX_LANES, ObjectModel, PhysicsConfig,
    QdConfig, decode_genome, evaluate_grasp, random_genome, simulate_batch, simulate_chunks,
};

/// Substeps of the reference's closing steps: outcomes at 32 and at 64 agree on 96 % of the
/// genomes.
const REFERENCE_SUBSTEPS: usize = 64;

/// Substeps of the reference's shaking steps: the same substep length as its closing ones.
fn reference_shake_substeps(physics: &PhysicsConfig) -> usize {
    (REFERENCE_SUBSTEPS as f32 * physics.shake_dt_s / physics.dt_s).round() as usize
}

/// The reference's settings: [`REFERENCE_SUBSTEPS`], the plain finer solver (its drops not
/// confirmed again).
fn reference_physics(physics: &PhysicsConfig) -> PhysicsConfig {
    PhysicsConfig {
        substeps: REFERENCE_SUBSTEPS,
        shake_substeps: reference_shake_substeps(physics),
        confirm_drops_factor: 1,
        ..physics.clone()
    }
}

fn held(
    model: &ObjectModel,
    cfg: &QdConfig,
    physics: &PhysicsConfig,
    genomes: &[Genome],
) -> Vec<bool> {
    genomes
        .par_iter()
        .map(|g| {
            let pose = decode_genome(model, cfg, g);
            evaluate_grasp(model, &cfg.hand, physics, &pose, cfg.friction).status
                == GraspStatus::Held
        })
        .collect()
}

/// Held counts of `n` random genomes of `name` at the default settings and at
/// [`REFERENCE_SUBSTEPS`], the reference on a collision mesh decimated to within
/// `reference_error` (m; `None`: the default's own mesh): asserts that the default holds at
/// least 85 % of what the reference holds and at most 10 % more.
fn outcomes_agree_with_reference(name: &str, n: usize, reference_error: Option<f32>) {
    let object = bundled(name);
    let cfg = QdConfig::default();
    let model = ObjectModel::new(&object, cfg.physics.density_kg_per_m3).unwrap();
    let finer = reference_error.map(|error| {
        ObjectModel::with_collision_error(&object, cfg.physics.density_kg_per_m3, error).unwrap()
    });
    let reference_model = finer.as_ref().unwrap_or(&model);
    let reference_error = reference_error.unwrap_or(COLLISION_MESH_ERROR);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let genomes: Vec<Genome> = (0..n).map(|_| random_genome(&mut rng)).collect();
    let reference = reference_physics(&cfg.physics);
    let by_default = held(&model, &cfg, &cfg.physics, &genomes);
    let by_reference = held(reference_model, &cfg, &reference, &genomes);
    let reference_held = by_reference.iter().filter(|&&h| h).count();
    let both = by_default
        .iter()
        .zip(&by_reference)
        .filter(|(a, b)| **a && **b)
        .count();
    let default_only = by_default
        .iter()
        .zip(&by_reference)
        .filter(|(a, b)| **a && !**b)
        .count();
    eprintln!(
        "{name}: {reference_held} held at {REFERENCE_SUBSTEPS} / {} substeps (closing / shake) \
         on a mesh within {:.2} mm ({} triangles), {both} of them also at {} / {} \
         ({} triangles), {default_only} held only there",
        reference.shake_substeps,
        reference_error * 1e3,
        reference_model.pieces,
        cfg.physics.substeps,
        cfg.physics.shake_substeps,
        model.pieces,
    );
    // Enough genomes hold for the comparison to mean something.
    assert!(reference_held >= 40, "{name}: {reference_held}");
    let recall = both as f64 / reference_held as f64;
    let extra = default_only as f64 / reference_held as f64;
    assert!(
        recall >= 0.85,
        "{name}: only {both} of {reference_held} reference grasps held"
    );
    assert!(
        extra <= 0.1,
        "{name}: {default_only} grasps held that the reference drops"
    );
}

/// `n` random genomes' grasps on `model` at its nominal pose, shaken to the end.
fn random_specs(
    model: &ObjectModel,
    cfg: &QdConfig,
    rng: &mut rand_chacha::ChaCha8Rng,
    n: usize,
) -> Vec<EpisodeSpec> {
    (0..n)
        .map(|_| EpisodeSpec::nominal(decode_genome(model, cfg, &random_genome(rng)), cfg.friction))
        .collect()
}

/// The first `wanted` random genomes of `name` that the default settings drop, run as the search
/// runs them (chunks of 32 side by side, their drops checked together), then run again side by
/// side at the reference's settings: asserts that at least `min_share` of them fail there too
/// (are not held: a failure stays a failure, whether it drops or its fingers end without
/// contact). Returns the reference's held share of the [`GraspStatus::Unsettled`] grasps met on
/// the way, and their count.
fn drops_agree_with_reference(name: &str, wanted: usize, min_share: f64) -> (f64, usize) {
    let object = bundled(name);
    let cfg = QdConfig::default();
    let model = ObjectModel::new(&object, cfg.physics.density_kg_per_m3).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut dropped: Vec<EpisodeSpec> = Vec::new();
    let mut unsettled: Vec<EpisodeSpec> = Vec::new();
    let mut drawn = 0;
    while dropped.len() < wanted && drawn < 40_000 {
        let specs = random_specs(&model, &cfg, &mut rng, 512);
        drawn += specs.len();
        let outcomes = simulate_chunks(&model, &cfg.hand, &cfg.physics, &specs, 32, MAX_LANES);
        for (spec, outcome) in specs.into_iter().zip(outcomes) {
            match outcome.status {
                GraspStatus::Dropped => dropped.push(spec),
                GraspStatus::Unsettled => unsettled.push(spec),
                _ => {}
            }
        }
    }
    dropped.truncate(wanted);
    assert_eq!(dropped.len(), wanted, "{name}: {drawn} genomes drawn");
    let reference = reference_physics(&cfg.physics);
    let held_by_reference = |specs: &[EpisodeSpec]| -> usize {
        specs
            .par_chunks(8)
            .flat_map_iter(|chunk| simulate_batch(&model, &cfg.hand, &reference, chunk, MAX_LANES))
            .filter(|o| o.status == GraspStatus::Held)
            .count()
    };
    let held = held_by_reference(&dropped);
    let unsettled_held = held_by_reference(&unsettled);
    eprintln!(
        "{name}: of {wanted} grasps dropped by the default ({drawn} genomes drawn), {held} are held \
         at {REFERENCE_SUBSTEPS} / {} substeps; of {} unsettled, {unsettled_held}",
        reference.shake_substeps,
        unsettled.len()
    );
    let failed = wanted - held;
    assert!(
        failed as f64 >= min_share * wanted as f64,
        "{name}: {held} of {wanted} dropped grasps are held with many more substeps"
    );
    (
        unsettled_held as f64 / unsettled.len().max(1) as f64,
        unsettled.len(),
    )
}

/// A drop is confirmed with three times the substeps ([`PhysicsConfig::confirm_drops_factor`])
/// and rechecked with two, four and six times ([`PhysicsConfig::recheck_drops_factors`]):
/// without either, five to ten times the substeps hold half of the mug's drops. On 10,000
/// genomes they hold at most 2 % of the drops (BENCHMARKS.md, "Dropped verdicts").
#[test]
fn mug_drops_agree_with_many_more_substeps() {
    drops_agree_with_reference("mug", 40, 0.90);
}

/// The knife's drops at the edge of holding decide by the solver's order: 5, 6, 8 and 10 times
/// the substeps agree on 0.78-0.84 of their drops. Confirmed alone, five to ten times the
/// substeps hold 15-20 % of the drops; rechecked, 3-8 %, and the rechecks leave as unsettled
/// grasps that the reference holds about half of (a check that holds every drop, or none, fails
/// here).
#[test]
fn knife_drops_agree_with_many_more_substeps() {
    let (unsettled_held, unsettled) = drops_agree_with_reference("knife", 40, 0.90);
    assert!(unsettled >= 5, "{unsettled} unsettled grasps");
    assert!(
        (0.2..=0.8).contains(&unsettled_held),
        "the reference holds {unsettled_held:.2} of {unsettled} unsettled grasps"
    );
}

/// Collision mesh accuracy of the finer reference (m): a quarter of the default's, with about
/// eight times the triangles (knife 3,526 against 412, mug 7,536 against 1,112).
const FINE_MESH_ERROR: f32 = 0.00025;

#[test]
fn knife_outcomes_agree_with_many_more_substeps() {
    outcomes_agree_with_reference("knife", 200, None);
}

/// The mug is pinched on its thin wall, rim and handle: with friction solved only in the
/// relaxation pass (rapier's default) and 24 substeps, the settings before this test dropped
/// a fifth to a third of the grasps that many more substeps hold (here 55 of 66, 83 %).
#[test]
fn mug_outcomes_agree_with_many_more_substeps() {
    outcomes_agree_with_reference("mug", 800, None);
}

/// The default's collision mesh and steps against the object's finer geometry with the solver
/// converged: what the 1 mm mesh costs. On 300 knife and 1,200 mug genomes the default agrees
/// with it as well as the converged solver on the 1 mm mesh does (BENCHMARKS.md, "Against a
/// finer mesh").
#[test]
fn knife_outcomes_agree_with_a_finer_mesh() {
    outcomes_agree_with_reference("knife", 200, Some(FINE_MESH_ERROR));
}

/// As [`knife_outcomes_agree_with_a_finer_mesh`], on the mug's thin wall, rim and handle.
#[test]
fn mug_outcomes_agree_with_a_finer_mesh() {
    outcomes_agree_with_reference("mug", 800, Some(FINE_MESH_ERROR));
}

/// The search simulates grasps side by side in one world (`simulate_batch`): each one must
/// end as it does alone, up to the solver's order at the edge of holding, and a batch must
/// give the same outcomes every time.
#[test]
fn batched_episodes_agree_with_solo_episodes() {
    let object = bundled("knife");
    let cfg = QdConfig::default();
    let model = ObjectModel::new(&object, cfg.physics.density_kg_per_m3).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let specs = random_specs(&model, &cfg, &mut rng, 120);
    let solo: Vec<GraspStatus> = specs
        .par_iter()
        .map(|s| {
            evaluate_grasp(
                &model,
                &cfg.hand,
                &cfg.physics,
                &s.object_from_hand,
                s.friction,
            )
            .status
        })
        .collect();
    let batched = simulate_batch(&model, &cfg.hand, &cfg.physics, &specs, MAX_LANES);
    let again = simulate_batch(&model, &cfg.hand, &cfg.physics, &specs, MAX_LANES);
    assert_eq!(batched, again, "a batch must be deterministic");
    // Rejections come from the pre-checks alone, before any physics.
    for (s, b) in solo.iter().zip(&batched) {
        if b.steps == 0
            || matches!(
                s,
                GraspStatus::Collision | GraspStatus::Inside | GraspStatus::Miss
            )
        {
            assert_eq!(*s, b.status);
        }
    }
    let solo_held = solo.iter().filter(|s| **s == GraspStatus::Held).count();
    let agree = solo
        .iter()
        .zip(&batched)
        .filter(|(s, b)| (**s == GraspStatus::Held) == b.success())
        .count();
    eprintln!(
        "knife: {solo_held} held alone, {agree} of {} agree batched",
        specs.len()
    );
    assert!(solo_held >= 25, "{solo_held}");
    assert!(
        agree * 100 >= specs.len() * 93,
        "only {agree} of {} agree",
        specs.len()
    );
}
