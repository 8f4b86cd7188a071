//! The search: QD-Grasp-6DoF's genomes (`contact_me_scs`'s, and the plain 6-DoF pose), ME-scs
//! and a random baseline.

use super::QdError;
use super::episode::{
    EpisodeSpec, GraspOutcome, GraspStatus, MAX_LANES, PhysicsConfig, first_touch, simulate_batch,
    simulate_chunks, table_rejects,
};
use super::map_elites::{Cell, Elite, MapElites};
use super::model::ObjectModel;
use crate::archive::{Archive, Grasp};
use crate::hand::PandaHand;
use crate::object::Object;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Number of genes.
pub const GENES: usize = 7;

/// A genome: seven genes in [-1, 1], read as [`QdGenome`] says (see [`decode_genome`]).
/// [`QdGenome::Contact`]: genes 0-2, a point in the object's bounding box (snapped to the
/// nearest surface point); 3: rotation of the hand about the surface normal; 4: tilt of the
/// closing axis off the normal; 5: rotation about the approach axis; 6: stand-off along the
/// approach. [`QdGenome::Pose`]: genes 0-2, the TCP in the bounding box; 3-5, the hand's
/// orientation; 6 unused.
pub type Genome = [f32; GENES];

/// How a genome is read as a hand pose: QD-Grasp-6DoF's two genomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum QdGenome {
    /// Its `contact_me_scs` genome: a point snapped to the surface, the hand straddling the
    /// material there (most poses close on the object).
    #[default]
    Contact,
    /// Its plain 6-DoF genome: the TCP anywhere in the object's bounding box, the hand turned
    /// any way (most poses overlap the object or close on nothing). The baseline of the
    /// contact genome, and the kind of poses the pybullet anchor's rate was blended over.
    Pose,
}

impl std::str::FromStr for QdGenome {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "contact" => Ok(Self::Contact),
            "pose" => Ok(Self::Pose),
            other => Err(format!("unknown QD genome {other:?} (contact or pose)")),
        }
    }
}

/// The search algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum QdMethod {
    /// MAP-Elites sampling parents from successful elites first (QD-Grasp-6DoF's ME-scs).
    #[default]
    MeScs,
    /// Uniform random genomes (the baseline).
    Random,
}

impl std::str::FromStr for QdMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "me-scs" => Ok(Self::MeScs),
            "random" => Ok(Self::Random),
            other => Err(format!("unknown QD method {other:?} (me-scs or random)")),
        }
    }
}

/// Domain randomisation of the robustness replays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseConfig {
    /// RMS displacement of the object (m).
    #[serde(rename = "position")]
    pub position_m: f32,
    /// Standard deviation of the object's rotation angle (rad), about a random axis through its
    /// centre of mass.
    #[serde(rename = "rotation")]
    pub rotation_rad: f32,
    /// Friction coefficient range of the replays.
    pub friction: [f32; 2],
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            position_m: 0.005,
            rotation_rad: 3f32.to_radians(),
            friction: [0.5, 1.0],
        }
    }
}

/// Settings of the search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QdConfig {
    /// Evaluation budget (genomes simulated or rejected by the pre-checks).
    pub evaluations: u64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Algorithm.
    pub method: QdMethod,
    /// How genomes are read as hand poses.
    #[serde(default)]
    pub genome: QdGenome,
    /// Worker threads (`None`: all cores). The archive does not depend on it.
    pub threads: Option<usize>,
    /// Genomes per batch of mutations: they are drawn from the archive as it was before the
    /// batch, evaluated in parallel, and inserted in order, so the result is deterministic.
    pub batch_size: usize,
    /// Genomes per batch of random draws (the random method, and ME-scs before
    /// `initial_random`): they do not depend on the archive, so larger batches change nothing
    /// but how well the cores and the worlds' lanes are filled. Progress is reported, and a
    /// cancel takes effect, after each batch.
    #[serde(default = "random_batch_size_default")]
    pub random_batch_size: usize,
    /// The hand.
    pub hand: PandaHand,
    /// The episode.
    pub physics: PhysicsConfig,
    /// Friction coefficient of the nominal episode.
    pub friction: f32,
    /// Noisy replays per elite (K) for its robustness.
    pub replays: usize,
    /// Noise of the replays.
    pub noise: NoiseConfig,
    /// Edge of an archive cell (m).
    #[serde(rename = "cell_size")]
    pub cell_size_m: f32,
    /// Standard deviation of the Gaussian mutation (in gene units, genes span [-1, 1]). The
    /// default is QD-Grasp-6DoF's (`--sigma-mut 0.05`): against 0.04 it fills 4-20 % more
    /// cells for up to 7 % fewer successes (BENCHMARKS.md, "The mutation step").
    pub mutation_sigma: f32,
    /// Random genomes evaluated before mutation starts.
    pub initial_random: u64,
    /// Largest tilt of the closing axis off the surface normal, about the hand's x (rad).
    #[serde(rename = "max_approach_angle")]
    pub max_approach_angle_rad: f32,
    /// Largest rotation about the approach axis (rad).
    #[serde(rename = "max_closing_axis_rotation")]
    pub max_closing_axis_rotation_rad: f32,
    /// Stand-off range: TCP shift along the approach from the centre of the material (m).
    pub standoff: [f32; 2],
    /// Stop a grasp's shake once it has slipped as far as the elite of its cell
    /// ([`GraspStatus::Outclassed`]): slip only grows, so it could not replace that elite, and
    /// the archive is the one a full shake would give, at a fraction of the held grasps'
    /// cost. Off, every shake runs to the end and every success is counted.
    #[serde(default = "race_default")]
    pub race: bool,
}

fn race_default() -> bool {
    QdConfig::default().race
}

/// Sixteen chunks: up to sixteen cores share a batch of random draws (it never depends on
/// the thread count).
fn random_batch_size_default() -> usize {
    16 * RANDOM_CHUNK
}

impl Default for QdConfig {
    fn default() -> Self {
        Self {
            evaluations: 20_000,
            seed: 0,
            method: QdMethod::MeScs,
            genome: QdGenome::Contact,
            threads: None,
            batch_size: 64,
            random_batch_size: random_batch_size_default(),
            hand: PandaHand::default(),
            physics: PhysicsConfig::default(),
            friction: 1.0,
            replays: 4,
            noise: NoiseConfig::default(),
            cell_size_m: 0.01,
            mutation_sigma: 0.05,
            initial_random: 1000,
            max_approach_angle_rad: 25f32.to_radians(),
            max_closing_axis_rotation_rad: 25f32.to_radians(),
            standoff: [-0.02, 0.02],
            race: true,
        }
    }
}

/// Progress of a search, reported after every batch.
#[derive(Clone, Debug, PartialEq)]
pub struct QdProgress {
    /// Evaluations done.
    pub evaluations: u64,
    /// The budget.
    pub budget: u64,
    /// Successful evaluations so far (with raced shakes, those held to the end).
    pub successes: u64,
    /// Archive cells filled.
    pub cells: usize,
    /// Evaluations per second (wall time).
    pub evals_per_s: f64,
    /// `"search"` or `"robustness"`.
    pub phase: &'static str,
}

/// Counts of episode outcomes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QdStats {
    /// Outcomes by status, in the order of [`GraspStatus`].
    pub by_status: BTreeMap<GraspStatus, u64>,
    /// Successful evaluations (with raced shakes, those held to the end: a stopped shake is
    /// counted as [`GraspStatus::Outclassed`]).
    pub successes: u64,
    /// Evaluations done.
    pub evaluations: u64,
    /// Simulation steps run.
    pub steps: u64,
    /// Wall time of the search phase (s).
    pub search_s: f64,
    /// Wall time of the robustness replays (s).
    pub robustness_s: f64,
    /// Whether the search was cancelled.
    pub cancelled: bool,
    /// Genomes drawn again, not evaluated, because the table rejected their pose (with
    /// [`PhysicsConfig::table`](super::PhysicsConfig::table) only).
    #[serde(default)]
    pub table_redrawn: u64,
}

impl QdStats {
    /// Evaluations that ended with `status` (0 where none did).
    pub fn count(&self, status: GraspStatus) -> u64 {
        self.by_status.get(&status).copied().unwrap_or(0)
    }
}

/// Most genomes drawn for one evaluation while the table rejects their poses; the last one
/// drawn is evaluated (and counted as rejected by the table) whatever it is.
const TABLE_DRAWS: usize = 256;

/// A finished (or cancelled) search.
#[derive(Clone, Debug)]
pub struct QdRun {
    /// The archive.
    pub archive: Archive,
    /// What happened.
    pub stats: QdStats,
}

/// A frame whose z is `z` (unit), with a deterministic x.
fn frame_with_z(z: &Vector3<f32>) -> Rotation3<f32> {
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = helper.cross(z).normalize();
    let y = z.cross(&x);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, *z]))
}

/// The hand pose (`object_from_hand`) a genome stands for, read as [`QdConfig::genome`] says.
///
/// [`QdGenome::Contact`]: the grasp straddles the local material at the surface point: the
/// closing axis (hand +y) runs along the surface normal, so one pad lands on the surface point
/// and the other on the far side of the wall, handle or blade there; the TCP sits at the middle
/// of the material along the normal (its thickness measured with a ray into the exact shape),
/// so the pads are centred on it. The approach (hand +z) lies in the tangent plane, turned
/// about the normal by gene 3 (any direction); gene 4 tilts the hand about its x axis (the
/// closing axis off the normal, the approach off the tangent plane) by up to
/// `max_approach_angle`; gene 5 turns it about the approach by up to
/// `max_closing_axis_rotation`; gene 6 moves the TCP along the approach over `standoff`
/// (positive: the fingers reach further past the point).
///
/// [`QdGenome::Pose`]: the TCP in the bounding box, the hand turned any way (see
/// `decode_pose_genome`).
pub fn decode_genome(model: &ObjectModel, cfg: &QdConfig, g: &Genome) -> Isometry3<f32> {
    match cfg.genome {
        QdGenome::Contact => decode_contact_genome(model, cfg, g),
        QdGenome::Pose => decode_pose_genome(model, g),
    }
}

/// Gene `v` in [-1, 1] as a share of its range, [0, 1].
fn unit_share(v: f32) -> f32 {
    0.5 * (v.clamp(-1.0, 1.0) + 1.0)
}

/// The point of the object's bounding box that genes 0-2 stand for (both genomes).
fn box_point(model: &ObjectModel, g: &Genome) -> Point3<f32> {
    let (lo, hi) = model.bounds;
    lo + (hi - lo).component_mul(&Vector3::new(
        unit_share(g[0]),
        unit_share(g[1]),
        unit_share(g[2]),
    ))
}

/// QD-Grasp-6DoF's plain 6-DoF genome: genes 0-2 place the TCP in the object's bounding box
/// (as the contact genome's point, without the snap to the surface), genes 3-5 turn the hand
/// by Shoemake's map of the unit cube onto unit quaternions, which makes uniform genes a
/// uniform rotation (no pole, unlike Euler angles) and a small mutation a small turn (but
/// within a hair of gene 3's bounds, where the map's square roots stretch); gene 6 is unused.
fn decode_pose_genome(model: &ObjectModel, g: &Genome) -> Isometry3<f32> {
    let tcp = box_point(model, g);
    let [u1, u2, u3] = [g[3], g[4], g[5]].map(unit_share);
    let tau = std::f32::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    ));
    Isometry3::from_parts(Translation3::from(tcp.coords), rotation)
}

fn decode_contact_genome(model: &ObjectModel, cfg: &QdConfig, g: &Genome) -> Isometry3<f32> {
    let i = model.nearest_point(&box_point(model, g));
    let surface = model.points[i];
    let normal = model.normals[i];
    let thickness = model.thickness_at(&surface, &normal, cfg.hand.max_width_m);
    let centre = surface - normal * (0.5 * thickness);
    // Hand frame with +y = -normal (closing towards the material from the surface side),
    // +z = an approach in the tangent plane.
    let y = -normal;
    let t = frame_with_z(&y);
    let theta = g[3] * std::f32::consts::PI;
    let z = t * Vector3::new(theta.cos(), theta.sin(), 0.0);
    let x = y.cross(&z);
    let base = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let tilt = Rotation3::from_axis_angle(&Vector3::x_axis(), g[4] * cfg.max_approach_angle_rad);
    let spin =
        Rotation3::from_axis_angle(&Vector3::z_axis(), g[5] * cfg.max_closing_axis_rotation_rad);
    let rot = base * tilt * spin;
    let depth = cfg.standoff[0] + unit_share(g[6]) * (cfg.standoff[1] - cfg.standoff[0]);
    let tcp = centre + rot * Vector3::z() * depth;
    Isometry3::from_parts(
        Translation3::from(tcp.coords),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// The archive cell of a grasp position.
pub fn cell_of(p: &Point3<f32>, cell_size: f32) -> [i32; 3] {
    [p.x, p.y, p.z].map(|v| (v / cell_size).floor() as i32)
}

/// A genome drawn uniformly from [-1, 1] in every gene: the random baseline's draw and the
/// first exploration of ME-scs (also the fixed genome sets of the probes and tests).
pub fn random_genome(rng: &mut ChaCha8Rng) -> Genome {
    std::array::from_fn(|_| rng.random_range(-1.0f32..=1.0))
}

fn mutate(parent: &Genome, sigma: f32, rng: &mut ChaCha8Rng) -> Genome {
    let normal = Normal::new(0.0f32, sigma.max(1e-6)).expect("finite sigma");
    std::array::from_fn(|k| (parent[k] + normal.sample(rng)).clamp(-1.0, 1.0))
}

impl QdConfig {
    /// Checks every setting (batch sizes, cell size, friction, force limit, steps, threads), so
    /// that a caller can refuse bad settings before any other work; the search checks them too.
    pub fn validate(&self) -> Result<(), QdError> {
        validate(self)
    }
}

fn validate(cfg: &QdConfig) -> Result<(), QdError> {
    let bad = |m: String| Err(QdError::BadConfig(m));
    if cfg.batch_size == 0 || cfg.random_batch_size == 0 {
        return bad("batch sizes must be at least 1".into());
    }
    if !(cfg.cell_size_m.is_finite() && cfg.cell_size_m > 0.0) {
        return bad(format!("cell size {} must be > 0", cfg.cell_size_m));
    }
    if !(cfg.friction.is_finite() && cfg.friction >= 0.0) {
        return bad(format!("friction {} must be >= 0", cfg.friction));
    }
    if !(cfg.hand.max_force_n.is_finite() && cfg.hand.max_force_n > 0.0) {
        return bad(format!(
            "force limit {} N must be > 0",
            cfg.hand.max_force_n
        ));
    }
    for (what, dt) in [
        ("time step", cfg.physics.dt_s),
        ("shake time step", cfg.physics.shake_dt_s),
    ] {
        if !(dt.is_finite() && dt > 0.0 && dt < 0.1) {
            return bad(format!("{what} {dt} s out of range"));
        }
    }
    if cfg.threads == Some(0) {
        return bad("threads must be at least 1".into());
    }
    Ok(())
}

/// Robustness of a grasp: the share of `replays` noisy episodes (object pose and friction
/// randomised with a seed) that hold. Their drops are confirmed, not rechecked, as the
/// search's are: a recheck never makes a success.
pub fn robustness(
    model: &ObjectModel,
    cfg: &QdConfig,
    object_from_hand: &Isometry3<f32>,
    seed: u64,
) -> f32 {
    let specs: Vec<EpisodeSpec> = replays(model, cfg, object_from_hand, seed).collect();
    held_share(&simulate_batch(
        model,
        &cfg.hand,
        &cfg.physics.without_rechecks(),
        &specs,
        MAX_LANES,
    ))
}

/// The share of `outcomes` that held (0 for none).
fn held_share(outcomes: &[GraspOutcome]) -> f32 {
    if outcomes.is_empty() {
        return 0.0;
    }
    outcomes.iter().filter(|o| o.success()).count() as f32 / outcomes.len() as f32
}

/// The `cfg.replays` noisy episodes of a grasp, seeded with `seed`.
fn replays<'a>(
    model: &'a ObjectModel,
    cfg: &'a QdConfig,
    object_from_hand: &'a Isometry3<f32>,
    seed: u64,
) -> impl Iterator<Item = EpisodeSpec> + 'a {
    (0..cfg.replays).map(move |r| replay(model, cfg, object_from_hand, seed, r as u64))
}

/// Simulates `specs` on `pool`: the pre-checks of each first, then the episodes that pass them
/// in chunks of about `chunk` (sizes that differ by one at most), one set of worlds each, so
/// that the worlds' lanes are filled with episodes that run, however many the pre-checks reject
/// (on the mug 88 % of random 6-DoF poses, see [`RANDOM_CHUNK`]). The chunks depend on the specs
/// alone, never on the thread count, so the outcomes are deterministic; they come back in the
/// order of `specs`. The episodes that pass run their pre-checks again in [`simulate_chunks`], a
/// small part of an episode's cost. Drops are confirmed, not rechecked
/// ([`PhysicsConfig::without_rechecks`]): the archive keeps successes only, and a recheck only
/// tells an unsettled failure from a drop, so the search's `Dropped` counts hold its unsettled
/// grasps too.
fn simulate_in_chunks(
    pool: &rayon::ThreadPool,
    model: &ObjectModel,
    cfg: &QdConfig,
    specs: &[EpisodeSpec],
    chunk: usize,
) -> Vec<GraspOutcome> {
    pool.install(|| {
        let rejected: Vec<Option<GraspStatus>> = specs
            .par_iter()
            .map(|spec| first_touch(model, &cfg.hand, &cfg.physics, spec).err())
            .collect();
        let passed: Vec<EpisodeSpec> = specs
            .iter()
            .zip(&rejected)
            .filter(|(_, status)| status.is_none())
            .map(|(spec, _)| *spec)
            .collect();
        let chunks = passed.len().div_ceil(chunk.max(1)).max(1);
        let size = passed.len().div_ceil(chunks).max(1);
        let physics = cfg.physics.without_rechecks();
        let simulated = simulate_chunks(model, &cfg.hand, &physics, &passed, size, MAX_LANES);
        let mut simulated = simulated.into_iter();
        rejected
            .into_iter()
            .map(|status| match status {
                Some(status) => GraspOutcome::rejected(status),
                None => simulated
                    .next()
                    .expect("an outcome per episode that passed"),
            })
            .collect()
    })
}

/// Episodes of a search batch (those that pass the pre-checks) simulated in one pair of worlds
/// (closing, shaking), [`MAX_LANES`] side by side: a split of the batch that never depends on
/// the thread count, so the search stays deterministic for a seed. Larger chunks keep the lanes
/// fuller at the end of a chunk, when the last episodes close and shake with few neighbours
/// (mug, 20,000 ME-scs evaluations: 61.3 s at 32 genomes against 67.6 s at 16); 32 still gives
/// both cores a chunk of a batch of 64.
const EVAL_CHUNK: usize = 4 * MAX_LANES;

/// Episodes per pair of worlds while genomes are drawn at random. Few random poses pass the
/// pre-checks and fewer reach the shake (on the mug 12 % and 5.5 % of the 6-DoF poses), so the
/// worlds of a chunk of 64 genomes ran 4.2 of their 8 lanes while the fingers closed and 2.3
/// while they shook; 64 episodes that run fill them (7.1 and 5.2 with chunks of 512 genomes:
/// 1.14x the evaluations per second).
const RANDOM_CHUNK: usize = 8 * MAX_LANES;

/// The `replay`-th noisy episode of a grasp: object pose and friction drawn from the seed.
fn replay(
    model: &ObjectModel,
    cfg: &QdConfig,
    object_from_hand: &Isometry3<f32>,
    seed: u64,
    replay: u64,
) -> EpisodeSpec {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ replay.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let n = cfg.noise.position_m / 3f32.sqrt();
    let normal = Normal::new(0.0f32, n.max(1e-9)).expect("finite");
    let d = Vector3::new(
        normal.sample(&mut rng),
        normal.sample(&mut rng),
        normal.sample(&mut rng),
    );
    let axis = Vector3::new(
        rng.random_range(-1.0f32..1.0),
        rng.random_range(-1.0f32..1.0),
        rng.random_range(-1.0f32..1.0),
    );
    let angle = Normal::new(0.0f32, cfg.noise.rotation_rad.max(1e-9))
        .expect("finite")
        .sample(&mut rng);
    let rot = if axis.norm() > 1e-3 {
        UnitQuaternion::from_scaled_axis(axis.normalize() * angle)
    } else {
        UnitQuaternion::identity()
    };
    let [f0, f1] = cfg.noise.friction;
    let friction = if f1 > f0 {
        rng.random_range(f0..f1)
    } else {
        f0
    };
    let com = model.center_of_mass().coords;
    EpisodeSpec {
        object_from_hand: *object_from_hand,
        world_from_object: Translation3::from(com + d) * rot * Translation3::from(-com),
        friction,
        slip_limit_m: f32::INFINITY,
    }
}

/// Runs the search and the robustness replays, reporting progress after every batch; when
/// `cancel` is set it stops after the current batch and returns what was found (the elites
/// found so far still get their replays).
pub fn run_search(
    object: &Object,
    cfg: &QdConfig,
    progress: &dyn Fn(&QdProgress),
    cancel: &AtomicBool,
) -> Result<QdRun, QdError> {
    validate(cfg)?;
    let model = ObjectModel::new(object, cfg.physics.density_kg_per_m3)?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = cfg.threads {
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| QdError::BadConfig(format!("cannot start worker threads: {e}")))?;
    tracing::info!(
        object = %object.name,
        mass_kg = model.mass_kg,
        mass_model = ?model.mass_model,
        threads = pool.current_num_threads(),
        "QD search"
    );
    let started = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut grid = MapElites::default();
    let mut stats = QdStats::default();
    while stats.evaluations < cfg.evaluations {
        if cancel.load(Ordering::Relaxed) {
            stats.cancelled = true;
            break;
        }
        let explore = cfg.method == QdMethod::Random || stats.evaluations < cfg.initial_random;
        // Random draws do not depend on the archive: they go in larger batches and chunks
        // (up to the end of ME-scs's exploration, so that it ends where it did).
        let remaining = cfg.evaluations - stats.evaluations;
        let (n, chunk) = if explore {
            let phase = if cfg.method == QdMethod::Random {
                remaining
            } else {
                cfg.initial_random - stats.evaluations
            };
            let batch = cfg.random_batch_size as u64;
            (remaining.min(phase).min(batch) as usize, RANDOM_CHUNK)
        } else {
            (remaining.min(cfg.batch_size as u64) as usize, EVAL_CHUNK)
        };
        let parents = if explore { Vec::new() } else { grid.parents() };
        let genomes = draw_genomes(&model, cfg, &parents, n, &mut rng, &mut stats);
        let batch = decode_batch(&model, cfg, &grid, &genomes);
        let specs: Vec<EpisodeSpec> = batch.iter().map(|(_, _, spec)| *spec).collect();
        let outcomes = simulate_in_chunks(&pool, &model, cfg, &specs, chunk);
        for (genome, ((cell, pose, _), outcome)) in
            genomes.into_iter().zip(batch.into_iter().zip(outcomes))
        {
            stats.steps += u64::from(outcome.steps);
            *stats.by_status.entry(outcome.status).or_insert(0) += 1;
            if outcome.success() {
                stats.successes += 1;
            }
            grid.offer(
                cell,
                Elite {
                    genome,
                    pose,
                    outcome,
                },
            );
        }
        stats.evaluations += n as u64;
        let elapsed = started.elapsed().as_secs_f64().max(1e-9);
        progress(&QdProgress {
            evaluations: stats.evaluations,
            budget: cfg.evaluations,
            successes: stats.successes,
            cells: grid.cells(),
            evals_per_s: stats.evaluations as f64 / elapsed,
            phase: "search",
        });
    }
    stats.search_s = started.elapsed().as_secs_f64();

    let robust_started = Instant::now();
    let elites = grid.into_elites();
    let robustness_values = replay_elites(&pool, &model, cfg, &elites);
    stats.robustness_s = robust_started.elapsed().as_secs_f64();
    progress(&QdProgress {
        evaluations: stats.evaluations,
        budget: cfg.evaluations,
        successes: stats.successes,
        cells: elites.len(),
        evals_per_s: stats.evaluations as f64 / stats.search_s.max(1e-9),
        phase: "robustness",
    });
    let grasps = elites
        .into_iter()
        .zip(robustness_values)
        .map(|((cell, e), robustness)| Grasp {
            object_from_hand: e.pose,
            width_m: e.outcome.width_m,
            contact: e.outcome.contact,
            force_n: e.outcome.force_n,
            success: true,
            robustness,
            cell,
        })
        .collect();
    let archive = Archive {
        object: object.name.clone(),
        seed: cfg.seed,
        evaluations: stats.evaluations,
        elapsed_s: started.elapsed().as_secs_f64(),
        gripper: cfg.hand.spec(),
        grasps,
    };
    Ok(QdRun { archive, stats })
}

/// Draws a batch of `n` genomes: random ones without `parents`, else mutations of parents drawn
/// uniformly. On a table most random poses of a flat object come from below it: such a genome is
/// drawn again (up to [`TABLE_DRAWS`] times, a few corner checks each) rather than spending an
/// evaluation on it.
fn draw_genomes(
    model: &ObjectModel,
    cfg: &QdConfig,
    parents: &[&Elite],
    n: usize,
    rng: &mut ChaCha8Rng,
    stats: &mut QdStats,
) -> Vec<Genome> {
    let draw = |rng: &mut ChaCha8Rng| {
        if parents.is_empty() {
            random_genome(rng)
        } else {
            let p = parents[rng.random_range(0..parents.len())];
            mutate(&p.genome, cfg.mutation_sigma, rng)
        }
    };
    (0..n)
        .map(|_| {
            let mut g = draw(rng);
            let draws = if cfg.physics.table { TABLE_DRAWS } else { 1 };
            for _ in 1..draws {
                let pose = decode_genome(model, cfg, &g);
                if !table_rejects(model, &cfg.hand, &cfg.physics, &pose) {
                    break;
                }
                stats.table_redrawn += 1;
                g = draw(rng);
            }
            g
        })
        .collect()
}

/// Each genome's cell, pose and nominal episode; with racing, the episode stops once its slip
/// reaches that of its cell's elite.
fn decode_batch(
    model: &ObjectModel,
    cfg: &QdConfig,
    grid: &MapElites,
    genomes: &[Genome],
) -> Vec<(Cell, Isometry3<f32>, EpisodeSpec)> {
    genomes
        .iter()
        .map(|g| {
            let pose = decode_genome(model, cfg, g);
            let cell = cell_of(&Point3::from(pose.translation.vector), cfg.cell_size_m);
            let spec = EpisodeSpec {
                object_from_hand: pose,
                world_from_object: Isometry3::identity(),
                friction: cfg.friction,
                slip_limit_m: if cfg.race {
                    grid.slip_to_beat(&cell)
                } else {
                    f32::INFINITY
                },
            };
            (cell, pose, spec)
        })
        .collect()
}

/// Robustness: K noisy replays of every elite, all side by side in fixed chunks as in the
/// search; elite i's replays are seeded as [`robustness`] seeds them.
fn replay_elites(
    pool: &rayon::ThreadPool,
    model: &ObjectModel,
    cfg: &QdConfig,
    elites: &[(Cell, Elite)],
) -> Vec<f32> {
    if cfg.replays == 0 {
        return vec![0.0; elites.len()];
    }
    let replay_specs: Vec<EpisodeSpec> = elites
        .iter()
        .enumerate()
        .flat_map(|(i, (_, e))| replays(model, cfg, &e.pose, cfg.seed.wrapping_add(1 + i as u64)))
        .collect();
    let replayed = simulate_in_chunks(pool, model, cfg, &replay_specs, EVAL_CHUNK);
    replayed.chunks(cfg.replays).map(held_share).collect()
}

/// Generates a grasp archive for `object` (see [`run_search`]).
pub fn generate_archive(
    object: &Object,
    cfg: &QdConfig,
    progress: &dyn Fn(&QdProgress),
    cancel: &AtomicBool,
) -> Result<Archive, QdError> {
    run_search(object, cfg, progress, cancel).map(|r| r.archive)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qd::testutil::{box_mesh, object_from_mesh};

    #[test]
    fn every_outcome_stays_with_its_genome_when_the_prechecks_run_first() {
        // Random 6-DoF poses about a box: many collide or miss, the rest are simulated in
        // chunks of their own; each outcome must come back to its own pose.
        // 70 x 50 x 40 mm.
        let object = object_from_mesh("box", box_mesh(0.035, 0.025, 0.02), 3000);
        let cfg = QdConfig {
            genome: QdGenome::Pose,
            ..QdConfig::default()
        };
        let model = ObjectModel::new(&object, cfg.physics.density_kg_per_m3).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let specs: Vec<EpisodeSpec> = (0..96)
            .map(|_| {
                EpisodeSpec::nominal(
                    decode_genome(&model, &cfg, &random_genome(&mut rng)),
                    cfg.friction,
                )
            })
            .collect();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let outcomes = simulate_in_chunks(&pool, &model, &cfg, &specs, 8);
        assert_eq!(outcomes.len(), specs.len());
        let mut simulated = 0;
        for (k, (spec, outcome)) in specs.iter().zip(&outcomes).enumerate() {
            match first_touch(&model, &cfg.hand, &cfg.physics, spec) {
                Err(status) => {
                    assert_eq!(outcome.status, status, "pose {k}");
                    assert_eq!(outcome.steps, 0, "pose {k}");
                }
                Ok(_) => {
                    assert!(outcome.steps > 0, "pose {k}: {outcome:?}");
                    simulated += 1;
                }
            }
        }
        // A mix, in more than one chunk.
        assert!((9..=80).contains(&simulated), "{simulated} simulated");
    }
}
