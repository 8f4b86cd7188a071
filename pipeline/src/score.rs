//! The task scores of a grasp and the ranking of an archive.
//!
//! For a grasp g with contact point p_g and contact force F:
//! - L_g = the label of the object point nearest to p_g (a kd-tree over all points);
//! - d_task = the distance from p_g to the nearest point of the L_task part (a kd-tree over it).
//!
//! [`Scoring::Paper`] is exactly the paper's C(g, T) = K_force F + K_dist d_task if L_g =
//! L_grasp, else 0, with K_force = 10, K_dist = 1 by default. With F in N and d_task in m the
//! distance term is small, and F sits near the gripper's 70 N cap on most held grasps, so
//! K_force F decides alone: on the knife, cut, g* lies 11 mm from the blade.
//! [`ScoreConfig::normalized`] uses F / max F (max over the archive's successful grasps) and
//! d_task / (the object's bounding-box diagonal) instead, so both terms are in [0, 1] and the
//! gains weigh them directly.
//!
//! The other scorings are task-aware rankings measured against it on the development set
//! (`tagrasp eval --grasps`, `pipeline/tests/reason_gt.rs`); each scores the grasps on L_grasp
//! above 0 and orders them by tiers, the score being the tier plus a fraction in [0, 1):
//! - [`Scoring::Threshold`]: force as a threshold: a grasp pressing with at least
//!   [`FORCE_SHARE`] of the gripper's force cap is firm, and among firm grasps the one farthest
//!   from L_task wins (2 + d_task / diagonal); weaker grasps follow by force.
//! - [`Scoring::Lexicographic`]: d_task first (to the millimetre), then F.
//! - [`Scoring::Clearance`] (the default): the grasp's finger pads should close on L_grasp alone.
//!   Tier 1 for the grasps whose pads' footprint ([`pad_footprint`]: the object's points
//!   between the pads) holds a point of another part, tier 3 for those that touch L_grasp
//!   only; within each tier as [`Scoring::Threshold`]. Why: a contact point on L_grasp
//!   says nothing about the 19 mm pads around it, and where the force saturates the distance
//!   from L_task must decide.
//!
//! Only successful grasps (`success`) can score; a failed grasp has C = 0 and is never in the
//! control group. g* = argmax C, ties to the earlier archive index.

use crate::{Archive, Object, Vocabulary};
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use nalgebra::Point3;
use rand::SeedableRng as _;
use rayon::prelude::*;

/// The share of the gripper's force cap at which a grasp counts as firm in the tiered
/// scorings: the held grasps of the bundled archives press with 56-72 N (10th to 90th
/// percentile) against the Panda's 70 N, so nearly every held grasp is firm and the distance
/// from L_task decides among them.
pub const FORCE_SHARE: f32 = 0.8;

/// Margin (m) added around the pads' closing region when collecting [`pad_footprint`]: the
/// sampled surface points that the pads press on lie up to the sampling's spacing outside it.
pub const PAD_MARGIN_M: f32 = 0.002;

/// Which ranking of the archive (see the module documentation).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Scoring {
    /// The paper's C(g, T) = K_force F + K_dist d_task (normalised with `normalized`).
    Paper,
    /// Force as a threshold, then the distance from L_task.
    Threshold,
    /// The distance from L_task, then the force.
    Lexicographic,
    /// Pads on L_grasp only first, then as [`Scoring::Threshold`].
    #[default]
    Clearance,
}

impl Scoring {
    /// Every scoring, the paper's first.
    pub const ALL: [Scoring; 4] = [
        Scoring::Paper,
        Scoring::Threshold,
        Scoring::Lexicographic,
        Scoring::Clearance,
    ];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Threshold => "threshold",
            Self::Lexicographic => "lexicographic",
            Self::Clearance => "clearance",
        }
    }

    /// The scoring of a name ([`Scoring::name`]).
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name.trim())
    }

    /// The scoring a file names when it names none: files written before the scorings existed
    /// were ranked by the paper's score.
    pub fn unnamed() -> Self {
        Self::Paper
    }
}

impl std::fmt::Display for Scoring {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The scoring, its gains (used by [`Scoring::Paper`]) and whether they are normalised.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScoreConfig {
    /// Which ranking.
    #[serde(default = "Scoring::unnamed")]
    pub scoring: Scoring,
    /// K_force (per N, or per unit of F / max F when normalised).
    pub k_force: f32,
    /// K_dist (per m, or per unit of d_task / diagonal when normalised).
    pub k_dist: f32,
    /// Use F / max F and d_task / object diagonal.
    pub normalized: bool,
}

impl Default for ScoreConfig {
    fn default() -> Self {
        Self {
            scoring: Scoring::default(),
            k_force: 10.0,
            k_dist: 1.0,
            normalized: false,
        }
    }
}

impl ScoreConfig {
    /// The paper's score at its gains (K_force = 10, K_dist = 1, not normalised).
    pub fn paper() -> Self {
        Self {
            scoring: Scoring::Paper,
            ..Self::default()
        }
    }

    /// `scoring` at the default gains.
    pub fn with_scoring(scoring: Scoring) -> Self {
        Self {
            scoring,
            ..Self::default()
        }
    }
}

/// Why an archive could not be scored.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ScoreError {
    /// The object has no points.
    #[error("the object has no points to score against")]
    NoPoints,
    /// The vocabulary is not a partition of the object's points.
    #[error("the vocabulary does not fit the object: {0}")]
    Vocabulary(#[from] crate::vocabulary::VocabularyError),
    /// A label of the reasoner's answer is not in the vocabulary.
    #[error("{which} {label:?} is not a label of the vocabulary {labels:?}")]
    UnknownLabel {
        /// `"L_grasp"` or `"L_task"`.
        which: &'static str,
        /// The label.
        label: String,
        /// The vocabulary's labels.
        labels: Vec<String>,
    },
    /// A gain is not finite.
    #[error("the gains must be finite (k_force {k_force}, k_dist {k_dist})")]
    BadGains {
        /// K_force.
        k_force: f32,
        /// K_dist.
        k_dist: f32,
    },
}

/// One grasp's score.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScoredGrasp {
    /// Index of the grasp in the archive.
    pub archive_index: usize,
    /// C(g, T).
    pub score: f32,
    /// L_g: label index of the point nearest to p_g.
    pub grasped_label: u32,
    /// Distance from p_g to the nearest point of L_task (m), never normalised.
    #[serde(rename = "d_task")]
    pub d_task_m: f32,
}

/// The ranked archive for one task.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranking {
    /// The configuration used.
    pub config: ScoreConfig,
    /// L_grasp.
    pub grasp_label: String,
    /// L_task.
    pub task_label: String,
    /// Every grasp, best first; equal scores keep archive order.
    pub entries: Vec<ScoredGrasp>,
    /// max F over the successful grasps (the normaliser; 0 if there are none).
    pub max_force_n: f32,
    /// The object's bounding-box diagonal (m), the distance normaliser.
    pub diagonal_m: f32,
    /// The force at which a grasp is firm in the tiered scorings (N): [`FORCE_SHARE`] of the
    /// gripper's cap (of `max_force` when the archive gives no cap).
    pub firm_force_n: f32,
}

impl Ranking {
    /// g*: the best grasp, if any grasp scores above 0 (none when no successful grasp is on
    /// L_grasp).
    pub fn best(&self) -> Option<&ScoredGrasp> {
        self.entries.first().filter(|e| e.score > 0.0)
    }

    /// Grasps that scored above 0.
    pub fn num_on_grasp_part(&self) -> usize {
        self.entries.iter().filter(|e| e.score > 0.0).count()
    }

    /// A control group as in the paper's end-to-end study: `n` distinct successful grasps with
    /// C = 0, drawn with a seeded ChaCha8 generator (fewer when fewer exist). Returned as archive
    /// indices in the order drawn.
    pub fn control_group(&self, archive: &Archive, n: usize, seed: u64) -> Vec<usize> {
        let pool: Vec<usize> = self
            .entries
            .iter()
            .filter(|e| {
                e.score == 0.0
                    && archive
                        .grasps
                        .get(e.archive_index)
                        .is_some_and(|g| g.success)
            })
            .map(|e| e.archive_index)
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        rand::seq::index::sample(&mut rng, pool.len(), n.min(pool.len()))
            .into_iter()
            .map(|i| pool[i])
            .collect()
    }
}

/// A kd-tree over a set of points, answering "nearest point" queries.
pub struct PointIndex {
    tree: ImmutableKdTree<f32, u32, 3, 32>,
    len: usize,
}

impl PointIndex {
    /// Builds the index; `None` for an empty set.
    pub fn new(points: &[Point3<f32>]) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let coords: Vec<[f32; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        Some(Self {
            tree: ImmutableKdTree::new_from_slice(&coords),
            len: points.len(),
        })
    }

    /// Indices of the points within `radius` (m) of `p`, in no order.
    pub fn within(&self, p: &Point3<f32>, radius: f32) -> Vec<usize> {
        self.tree
            .within_unsorted::<SquaredEuclidean>(&[p.x, p.y, p.z], radius * radius)
            .into_iter()
            .map(|n| (n.item as usize).min(self.len - 1))
            .collect()
    }

    /// Index (into the slice it was built from) and distance (m) of the nearest point.
    pub fn nearest(&self, p: &Point3<f32>) -> (usize, f32) {
        let n = self.tree.nearest_one::<SquaredEuclidean>(&[p.x, p.y, p.z]);
        (
            (n.item as usize).min(self.len - 1),
            n.distance.max(0.0).sqrt(),
        )
    }
}

/// The object's points between a grasp's finger pads: the pads' closing region at the grasp's
/// opening (the Panda hand's pads, `hand`), grown by [`PAD_MARGIN_M`], placed at the grasp's
/// pose. Indices into `points`, ascending.
pub fn pad_footprint(
    points: &[Point3<f32>],
    index: &PointIndex,
    grasp: &crate::Grasp,
    hand: &crate::hand::PandaHand,
) -> Vec<usize> {
    let region = hand.closing_region(grasp.width_m.max(0.0));
    let half = region.half_extents + nalgebra::Vector3::repeat(PAD_MARGIN_M);
    let center = grasp.object_from_hand * region.center;
    let hand_from_object = grasp.object_from_hand.inverse();
    let mut inside: Vec<usize> = index
        .within(&center, half.norm())
        .into_iter()
        .filter(|&i| {
            let q = hand_from_object * points[i] - region.center;
            q.x.abs() <= half.x && q.y.abs() <= half.y && q.z.abs() <= half.z
        })
        .collect();
    inside.sort_unstable();
    inside
}

/// Scores every grasp of `archive` for L_grasp / L_task and ranks them (see the module docs).
pub fn score_archive(
    object: &Object,
    vocabulary: &Vocabulary,
    archive: &Archive,
    grasp_label: &str,
    task_label: &str,
    config: &ScoreConfig,
) -> Result<Ranking, ScoreError> {
    if !(config.k_force.is_finite() && config.k_dist.is_finite()) {
        return Err(ScoreError::BadGains {
            k_force: config.k_force,
            k_dist: config.k_dist,
        });
    }
    if object.points.is_empty() {
        return Err(ScoreError::NoPoints);
    }
    vocabulary.validate(object.points.len())?;
    let label_index = |which, label: &str| {
        vocabulary
            .index_of(label)
            .ok_or_else(|| ScoreError::UnknownLabel {
                which,
                label: label.to_owned(),
                labels: vocabulary.labels.clone(),
            })
    };
    let grasp_li = label_index("L_grasp", grasp_label)?;
    let task_li = label_index("L_task", task_label)?;
    let task_points: Vec<Point3<f32>> = object
        .points
        .iter()
        .zip(&vocabulary.point_label)
        .filter(|&(_, &l)| l == task_li)
        .map(|(p, _)| *p)
        .collect();
    let (all, task_index) = rayon::join(
        || PointIndex::new(&object.points),
        || PointIndex::new(&task_points),
    );
    // The partition invariant guarantees the task part has points.
    let (Some(all), Some(task_index)) = (all, task_index) else {
        return Err(ScoreError::NoPoints);
    };
    let max_force = archive
        .grasps
        .iter()
        .filter(|g| g.success && g.force_n.is_finite())
        .map(|g| g.force_n)
        .fold(0.0f32, f32::max);
    let diagonal = object.diagonal();
    let cap = archive.gripper.max_force_n;
    let firm_force = FORCE_SHARE
        * if cap.is_finite() && cap > 0.0 {
            cap
        } else {
            max_force
        };
    let hand = crate::hand::PandaHand::default();
    let mut entries: Vec<ScoredGrasp> = archive
        .grasps
        .par_iter()
        .with_min_len(1024)
        .enumerate()
        .map(|(archive_index, g)| {
            let (nearest, d_nearest) = all.nearest(&g.contact);
            let grasped_label = vocabulary.point_label[nearest];
            // When the nearest point of all is on L_task, it is also the nearest of L_task.
            let d_task = if grasped_label == task_li {
                d_nearest
            } else {
                task_index.nearest(&g.contact).1
            };
            let (force_term, dist_term) = if config.normalized {
                (
                    if max_force > 0.0 {
                        g.force_n / max_force
                    } else {
                        0.0
                    },
                    if diagonal > 0.0 {
                        d_task / diagonal
                    } else {
                        0.0
                    },
                )
            } else {
                (g.force_n, d_task)
            };
            let score = if g.success && grasped_label == grasp_li {
                let c = match config.scoring {
                    Scoring::Paper => config.k_force * force_term + config.k_dist * dist_term,
                    Scoring::Threshold => tiered(g.force_n, d_task, firm_force, diagonal),
                    Scoring::Lexicographic => lexicographic(g.force_n, d_task, max_force),
                    Scoring::Clearance => {
                        let clear = pad_footprint(&object.points, &all, g, &hand)
                            .iter()
                            .all(|&i| vocabulary.point_label[i] == grasp_li);
                        tiered(g.force_n, d_task, firm_force, diagonal)
                            + if clear { 2.0 } else { 0.0 }
                    }
                };
                if c.is_finite() { c } else { 0.0 }
            } else {
                0.0
            };
            ScoredGrasp {
                archive_index,
                score,
                grasped_label,
                d_task_m: d_task,
            }
        })
        .collect();
    // Stable sort: equal scores keep archive order.
    entries.sort_by(|a, b| b.score.total_cmp(&a.score));
    Ok(Ranking {
        config: *config,
        grasp_label: grasp_label.to_owned(),
        task_label: task_label.to_owned(),
        entries,
        max_force_n: max_force,
        diagonal_m: diagonal,
        firm_force_n: firm_force,
    })
}

/// The largest fraction used within a tier, so that a tier never reaches the next one.
const BELOW_ONE: f32 = 0.999;

/// Force as a threshold: 2 + d_task / diagonal for a firm grasp (F >= `firm_force`), else
/// 1 + F / firm_force; always at least 1 for a grasp on L_grasp.
fn tiered(force: f32, d_task: f32, firm_force: f32, diagonal: f32) -> f32 {
    let fraction = |x: f32| {
        if x.is_finite() {
            x.clamp(0.0, BELOW_ONE)
        } else {
            0.0
        }
    };
    if firm_force > 0.0 && force >= firm_force {
        2.0 + fraction(if diagonal > 0.0 {
            d_task / diagonal
        } else {
            0.0
        })
    } else if firm_force > 0.0 {
        1.0 + fraction(force / firm_force)
    } else {
        1.0
    }
}

/// d_task in whole millimetres first, then F: 1 + mm + F / max F (kept below the next mm).
fn lexicographic(force: f32, d_task: f32, max_force: f32) -> f32 {
    let mm = (d_task * 1000.0).floor().max(0.0);
    let f = if max_force > 0.0 && force.is_finite() {
        (force / max_force).clamp(0.0, BELOW_ONE)
    } else {
        0.0
    };
    1.0 + mm + f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Grasp, GripperSpec};
    use nalgebra::{Isometry3, Vector3};
    use rand::Rng as _;

    /// A rod along x from 0 to 0.2 m: x < 0.1 is "handle", the rest "head".
    fn rod() -> (Object, Vocabulary) {
        let points: Vec<Point3<f32>> = (0..=200)
            .flat_map(|i| {
                let x = i as f32 * 0.001;
                [Point3::new(x, 0.01, 0.0), Point3::new(x, -0.01, 0.0)]
            })
            .collect();
        let point_label = points.iter().map(|p| u32::from(p.x >= 0.1)).collect();
        let object = Object {
            name: "rod".into(),
            normals: vec![Vector3::z(); points.len()],
            points,
            ..Default::default()
        };
        let vocabulary = Vocabulary {
            labels: vec!["handle".into(), "head".into()],
            point_label,
        };
        (object, vocabulary)
    }

    fn grasp(x: f32, force: f32) -> Grasp {
        Grasp {
            object_from_hand: Isometry3::translation(x, 0.0, 0.05),
            width_m: 0.02,
            contact: Point3::new(x, 0.01, 0.0),
            force_n: force,
            success: true,
            robustness: 1.0,
            cell: [0, 0, 0],
        }
    }

    fn archive(grasps: Vec<Grasp>) -> Archive {
        Archive {
            object: "rod".into(),
            seed: 0,
            evaluations: grasps.len() as u64,
            elapsed_s: 0.0,
            gripper: GripperSpec {
                name: "franka_panda_hand".into(),
                max_width_m: 0.08,
                flange_to_tcp_m: 0.1034,
                max_force_n: 70.0,
            },
            grasps,
        }
    }

    /// The ranking for grasping the handle to use the head, with the paper's score and gains.
    fn rank(object: &Object, vocabulary: &Vocabulary, archive: &Archive) -> Ranking {
        score_archive(
            object,
            vocabulary,
            archive,
            "handle",
            "head",
            &ScoreConfig::paper(),
        )
        .unwrap()
    }

    #[test]
    fn off_grasp_part_scores_zero_and_force_and_distance_win() {
        let (object, vocabulary) = rod();
        let a = archive(vec![
            grasp(0.15, 60.0), // on the head: 0
            grasp(0.05, 30.0), // handle, d_task 0.05
            grasp(0.02, 30.0), // handle, farther from the head: wins over the previous
            grasp(0.09, 40.0), // handle, more force: best
        ]);
        let r = rank(&object, &vocabulary, &a);
        let order: Vec<usize> = r.entries.iter().map(|e| e.archive_index).collect();
        assert_eq!(order, vec![3, 2, 1, 0]);
        assert_eq!(r.entries[3].score, 0.0);
        assert_eq!(r.entries[3].grasped_label, 1);
        let best = r.best().unwrap();
        assert_eq!(best.archive_index, 3);
        assert!((best.d_task_m - 0.01).abs() < 1e-4, "{}", best.d_task_m);
        assert!((best.score - (400.0 + 0.01)).abs() < 1e-3);
        let second = &r.entries[1];
        assert!((second.score - (300.0 + 0.08)).abs() < 1e-3);
    }

    #[test]
    fn labels_and_d_task_are_those_of_a_linear_scan() {
        // A noisy tube 0.2 m long in three parts, and contacts both on it and far off it (up
        // to 0.15 m away, where the bounded search matters most), in random archive order.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let points: Vec<Point3<f32>> = (0..3000)
            .map(|_| {
                let x = rng.random_range(0.0..0.2f32);
                let a = rng.random_range(0.0..std::f32::consts::TAU);
                let r = 0.02 + rng.random_range(-0.002..0.002f32);
                Point3::new(x, r * a.cos(), r * a.sin())
            })
            .collect();
        let point_label: Vec<u32> = points
            .iter()
            .map(|p| u32::from(p.x >= 0.08) + u32::from(p.x >= 0.15))
            .collect();
        let grasps: Vec<Grasp> = (0..2000)
            .map(|i| {
                let contact = if i % 3 == 0 {
                    Point3::new(
                        rng.random_range(-0.15..0.35f32),
                        rng.random_range(-0.15..0.15f32),
                        rng.random_range(-0.15..0.15f32),
                    )
                } else {
                    points[rng.random_range(0..points.len())]
                        + Vector3::new(0.0, 0.0, rng.random_range(-0.003..0.003f32))
                };
                Grasp {
                    contact,
                    ..grasp(0.0, rng.random_range(10.0..70.0))
                }
            })
            .collect();
        let object = Object {
            name: "tube".into(),
            normals: vec![Vector3::z(); points.len()],
            points,
            ..Default::default()
        };
        let vocabulary = Vocabulary {
            labels: vec!["handle".into(), "body".into(), "head".into()],
            point_label,
        };
        let a = archive(grasps);
        let r = rank(&object, &vocabulary, &a);
        assert_eq!(r.entries.len(), a.grasps.len());
        let mut seen = vec![false; a.grasps.len()];
        for e in &r.entries {
            seen[e.archive_index] = true;
            let c = a.grasps[e.archive_index].contact;
            let distance = |p: &Point3<f32>| (p - c).norm();
            let nearest = (0..object.points.len())
                .min_by(|&i, &j| {
                    distance(&object.points[i]).total_cmp(&distance(&object.points[j]))
                })
                .unwrap();
            let d_task = object
                .points
                .iter()
                .zip(&vocabulary.point_label)
                .filter(|&(_, &l)| l == 2)
                .map(|(p, _)| distance(p))
                .fold(f32::INFINITY, f32::min);
            assert_eq!(
                e.grasped_label, vocabulary.point_label[nearest],
                "grasp {}",
                e.archive_index
            );
            assert!(
                (e.d_task_m - d_task).abs() < 1e-6,
                "grasp {}: d_task {} vs {d_task}",
                e.archive_index,
                e.d_task_m
            );
            let expected = if e.grasped_label == 0 {
                10.0 * a.grasps[e.archive_index].force_n + d_task
            } else {
                0.0
            };
            assert!(
                (e.score - expected).abs() < 1e-3,
                "grasp {}",
                e.archive_index
            );
        }
        assert!(seen.iter().all(|&s| s), "every grasp is ranked once");
        assert!(r.entries.windows(2).all(|w| w[0].score >= w[1].score));
    }

    #[test]
    fn normalised_terms_are_in_units_of_max_force_and_diagonal() {
        let (object, vocabulary) = rod();
        let a = archive(vec![grasp(0.05, 35.0), grasp(0.0, 70.0)]);
        let config = ScoreConfig {
            scoring: Scoring::Paper,
            k_force: 1.0,
            k_dist: 1.0,
            normalized: true,
        };
        let r = score_archive(&object, &vocabulary, &a, "handle", "head", &config).unwrap();
        let diag = object.diagonal();
        assert!((r.max_force_n - 70.0).abs() < 1e-6);
        let e0 = r.entries.iter().find(|e| e.archive_index == 0).unwrap();
        let e1 = r.entries.iter().find(|e| e.archive_index == 1).unwrap();
        assert!((e0.score - (0.5 + 0.05 / diag)).abs() < 1e-3);
        assert!((e1.score - (1.0 + 0.1 / diag)).abs() < 1e-3);
        // With a large distance gain, the grasp far from the head wins even with less force:
        // unnormalised, 1 N outweighs 1 m, so distance never decides at the default gains.
        let a = archive(vec![grasp(0.09, 70.0), grasp(0.0, 60.0)]);
        let far = ScoreConfig {
            scoring: Scoring::Paper,
            k_force: 1.0,
            k_dist: 10.0,
            normalized: true,
        };
        let r = score_archive(&object, &vocabulary, &a, "handle", "head", &far).unwrap();
        assert_eq!(r.best().unwrap().archive_index, 1);
        let r = rank(&object, &vocabulary, &a);
        assert_eq!(r.best().unwrap().archive_index, 0);
    }

    #[test]
    fn ties_keep_archive_order_and_failures_score_zero() {
        let (object, vocabulary) = rod();
        let mut failed = grasp(0.0, 70.0);
        failed.success = false;
        let a = archive(vec![grasp(0.05, 30.0), failed, grasp(0.05, 30.0)]);
        let r = rank(&object, &vocabulary, &a);
        let order: Vec<usize> = r.entries.iter().map(|e| e.archive_index).collect();
        assert_eq!(order, vec![0, 2, 1]);
        assert_eq!(r.entries[2].score, 0.0);
    }

    #[test]
    fn control_group_is_seeded_and_off_part() {
        let (object, vocabulary) = rod();
        let mut grasps: Vec<Grasp> = (0..20)
            .map(|i| grasp(0.1 + i as f32 * 0.005, 50.0))
            .collect();
        grasps.push(grasp(0.05, 50.0));
        let a = archive(grasps);
        let r = rank(&object, &vocabulary, &a);
        let c1 = r.control_group(&a, 3, 7);
        let c2 = r.control_group(&a, 3, 7);
        assert_eq!(c1, c2);
        assert_eq!(c1.len(), 3);
        assert!(c1.iter().all(|&i| i < 20));
        assert_ne!(c1, r.control_group(&a, 3, 8));
        assert_eq!(r.control_group(&a, 100, 0).len(), 20);
    }

    /// A grasp on the rod whose pads close across the rod at `x` (approach along -z, closing
    /// along y), with force `force`.
    fn pad_grasp(x: f32, force: f32) -> Grasp {
        Grasp {
            object_from_hand: Isometry3::translation(x, 0.0, 0.0),
            width_m: 0.02,
            contact: Point3::new(x, 0.01, 0.0),
            ..grasp(x, force)
        }
    }

    /// g*'s archive index with L_grasp "handle" and L_task "head" under `scoring`.
    fn best_on_handle(
        object: &Object,
        vocabulary: &Vocabulary,
        archive: &Archive,
        scoring: Scoring,
    ) -> usize {
        score_archive(
            object,
            vocabulary,
            archive,
            "handle",
            "head",
            &ScoreConfig::with_scoring(scoring),
        )
        .unwrap()
        .best()
        .unwrap()
        .archive_index
    }

    #[test]
    fn the_paper_score_ignores_distance_where_force_saturates_and_the_others_do_not() {
        let (object, vocabulary) = rod();
        // Both on the handle and firm; the paper's score takes the 1 N stronger grasp next to
        // the head, the task-aware scorings the one 9 cm from it.
        let a = archive(vec![pad_grasp(0.095, 70.0), pad_grasp(0.01, 69.0)]);
        let best = |scoring| best_on_handle(&object, &vocabulary, &a, scoring);
        assert_eq!(best(Scoring::Paper), 0);
        assert_eq!(best(Scoring::Threshold), 1);
        assert_eq!(best(Scoring::Lexicographic), 1);
        assert_eq!(best(Scoring::Clearance), 1);
        // A weak grasp (below FORCE_SHARE of the 70 N cap) loses to a firm one even when it is
        // farther from the head, except for the lexicographic ranking.
        let a = archive(vec![pad_grasp(0.06, 60.0), pad_grasp(0.0, 40.0)]);
        let r = score_archive(
            &object,
            &vocabulary,
            &a,
            "handle",
            "head",
            &ScoreConfig::with_scoring(Scoring::Threshold),
        )
        .unwrap();
        assert_eq!(r.best().unwrap().archive_index, 0);
        assert!((r.firm_force_n - 56.0).abs() < 1e-4);
        assert!(r.entries.iter().all(|e| e.score >= 1.0));
        let r = score_archive(
            &object,
            &vocabulary,
            &a,
            "handle",
            "head",
            &ScoreConfig::with_scoring(Scoring::Lexicographic),
        )
        .unwrap();
        assert_eq!(r.best().unwrap().archive_index, 1);
    }

    #[test]
    fn clearance_prefers_pads_on_the_grasp_part_alone() {
        let (object, vocabulary) = rod();
        // At x = 0.095 the 19 mm pads reach over the head (x >= 0.1); at 0.05 they do not.
        let near = pad_grasp(0.095, 70.0);
        let index = PointIndex::new(&object.points).unwrap();
        let hand = crate::hand::PandaHand::default();
        let footprint = pad_footprint(&object.points, &index, &near, &hand);
        assert!(
            footprint.iter().any(|&i| vocabulary.point_label[i] == 1),
            "the pads at 0.095 m touch the head"
        );
        assert!(footprint.iter().all(|&i| {
            let x = object.points[i].x;
            (0.095 - 0.0095 - PAD_MARGIN_M..=0.095 + 0.0095 + PAD_MARGIN_M).contains(&x)
        }));
        let clear = pad_grasp(0.05, 60.0);
        let footprint = pad_footprint(&object.points, &index, &clear, &hand);
        assert!(!footprint.is_empty());
        assert!(footprint.iter().all(|&i| vocabulary.point_label[i] == 0));
        // A far-off pose has an empty footprint.
        let mut away = clear.clone();
        away.object_from_hand = Isometry3::translation(1.0, 1.0, 1.0);
        assert!(pad_footprint(&object.points, &index, &away, &hand).is_empty());
        // A sliver labelled "cap" at the handle's far end (x < 0.004): grasp 0, 5 mm from the
        // end, is the farthest from the head but its pads close over the cap; grasp 1 is clear.
        let (object2, mut vocabulary2) = rod();
        vocabulary2.labels.push("cap".into());
        for (l, p) in vocabulary2.point_label.iter_mut().zip(&object2.points) {
            if p.x < 0.0035 {
                *l = 2;
            }
        }
        let a = archive(vec![pad_grasp(0.005, 70.0), pad_grasp(0.03, 70.0)]);
        let best = |scoring| best_on_handle(&object2, &vocabulary2, &a, scoring);
        assert_eq!(best(Scoring::Threshold), 0);
        assert_eq!(best(Scoring::Clearance), 1);
    }

    #[test]
    fn scoring_names_round_trip_and_old_files_read_as_the_paper() {
        for s in Scoring::ALL {
            assert_eq!(Scoring::parse(s.name()), Some(s));
            assert_eq!(
                serde_json::to_value(s).unwrap(),
                serde_json::json!(s.name())
            );
        }
        assert_eq!(Scoring::parse("nonsense"), None);
        assert_eq!(ScoreConfig::default().scoring, Scoring::Clearance);
        let old: ScoreConfig =
            serde_json::from_str(r#"{"k_force": 10, "k_dist": 1, "normalized": false}"#).unwrap();
        assert_eq!(old, ScoreConfig::paper());
    }

    #[test]
    fn errors() {
        let (object, vocabulary) = rod();
        let a = archive(vec![grasp(0.05, 30.0)]);
        let c = ScoreConfig::default();
        assert!(matches!(
            score_archive(&object, &vocabulary, &a, "blade", "head", &c),
            Err(ScoreError::UnknownLabel {
                which: "L_grasp",
                ..
            })
        ));
        assert!(matches!(
            score_archive(&object, &vocabulary, &a, "handle", "tip", &c),
            Err(ScoreError::UnknownLabel {
                which: "L_task",
                ..
            })
        ));
        let empty = Object::default();
        assert_eq!(
            score_archive(&empty, &vocabulary, &a, "handle", "head", &c),
            Err(ScoreError::NoPoints)
        );
        let mut short = vocabulary.clone();
        short.point_label.pop();
        assert!(matches!(
            score_archive(&object, &short, &a, "handle", "head", &c),
            Err(ScoreError::Vocabulary(_))
        ));
        let nan = ScoreConfig {
            k_force: f32::NAN,
            ..c
        };
        assert!(score_archive(&object, &vocabulary, &a, "handle", "head", &nan).is_err());
    }
}
