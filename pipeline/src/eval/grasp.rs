//! g* against the ground truth: whether the best grasp of each scoring lies in the people's
//! grasp region, and how far it is from L_task.
//!
//! g* lies in the region when every object point between its finger pads
//! ([`crate::score::pad_footprint`]) has a ground-truth weight of at least [`REGION_WEIGHT`]
//! (the point nearest to its contact p_g when no point lies between the pads): a contact point
//! on the right part with the pads reaching over the blade is not a grasp on the handle. The
//! looser reading, the contact's nearest point alone, is reported beside it.

use super::{EvalError, GtObject, TaskRegions};
use crate::hand::PandaHand;
use crate::reason::{Reasoner, reason_runs};
use crate::score::{PointIndex, ScoreConfig, Scoring, pad_footprint, score_archive};
use crate::{Archive, Object, TaskParts, Vocabulary};
use serde::{Deserialize, Serialize};

/// The ground-truth weight at or above which a point is in the grasp region.
pub const REGION_WEIGHT: f32 = 0.5;

/// g* of one scoring for one combination.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestGraspResult {
    /// Object name.
    pub object: String,
    /// Task.
    pub task: String,
    /// The scoring that ranked the archive.
    pub scoring: Scoring,
    /// L_grasp.
    pub grasp_label: String,
    /// L_task.
    pub task_label: String,
    /// g*'s archive index; `None` when no successful grasp lies on L_grasp.
    pub best: Option<usize>,
    /// Every object point between g*'s pads has a weight of at least [`REGION_WEIGHT`].
    pub in_region: bool,
    /// The object point nearest to g*'s contact has a weight of at least [`REGION_WEIGHT`].
    pub contact_in_region: bool,
    /// Object points between g*'s pads.
    pub pad_points: usize,
    /// g*'s distance from L_task (m), as the ranking measured it.
    pub d_task: Option<f32>,
    /// g*'s contact force (N).
    pub force: Option<f32>,
}

/// The figures of one scoring over a set of combinations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScoringSummary {
    /// The scoring.
    pub scoring: Scoring,
    /// Combinations ranked.
    pub combinations: usize,
    /// Combinations with a g*.
    pub with_best: usize,
    /// Combinations whose g* lies in the region (pads).
    pub in_region: usize,
    /// `in_region / combinations`.
    pub in_region_share: f64,
    /// Share of combinations whose g*'s contact lies in the region.
    pub contact_in_region_share: f64,
    /// Mean d_task of g* over the combinations with one (m).
    pub mean_d_task_m: f64,
    /// Smallest d_task of g* over the combinations with one, excluding those where L_task is
    /// L_grasp (m).
    pub min_d_task_m: f64,
}

/// The report of a g* evaluation (`tagrasp-grasp-eval/1`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspReport {
    /// `"tagrasp-grasp-eval/1"`.
    pub format: String,
    /// What made the segmentation.
    pub segmentation: String,
    /// Which reasoner answered.
    pub reasoner: String,
    /// Every combination and scoring, sorted by object, task, then the scorings' order.
    pub results: Vec<BestGraspResult>,
    /// One summary per scoring, in the order given.
    pub summaries: Vec<ScoringSummary>,
}

impl GraspReport {
    /// Builds the report (sorting and summarising) from per-combination results, for
    /// `scorings` in that order.
    pub fn new(
        segmentation: &str,
        reasoner: &str,
        scorings: &[Scoring],
        mut results: Vec<BestGraspResult>,
    ) -> Self {
        let order = |s: Scoring| scorings.iter().position(|&x| x == s).unwrap_or(usize::MAX);
        results.sort_by(|a, b| {
            (&a.object, &a.task, order(a.scoring)).cmp(&(&b.object, &b.task, order(b.scoring)))
        });
        let summaries = scorings
            .iter()
            .map(|&scoring| {
                let rs: Vec<&BestGraspResult> =
                    results.iter().filter(|r| r.scoring == scoring).collect();
                let n = rs.len().max(1) as f64;
                let d: Vec<f64> = rs.iter().filter_map(|r| r.d_task).map(f64::from).collect();
                let apart: Vec<f64> = rs
                    .iter()
                    .filter(|r| r.grasp_label != r.task_label)
                    .filter_map(|r| r.d_task)
                    .map(f64::from)
                    .collect();
                ScoringSummary {
                    scoring,
                    combinations: rs.len(),
                    with_best: d.len(),
                    in_region: rs.iter().filter(|r| r.in_region).count(),
                    in_region_share: rs.iter().filter(|r| r.in_region).count() as f64 / n,
                    contact_in_region_share: rs.iter().filter(|r| r.contact_in_region).count()
                        as f64
                        / n,
                    mean_d_task_m: d.iter().sum::<f64>() / d.len().max(1) as f64,
                    min_d_task_m: apart.iter().copied().fold(f64::INFINITY, f64::min),
                }
            })
            .collect();
        Self {
            format: "tagrasp-grasp-eval/1".to_owned(),
            segmentation: segmentation.to_owned(),
            reasoner: reasoner.to_owned(),
            results,
            summaries,
        }
    }

    /// The summary of one scoring.
    pub fn summary(&self, scoring: Scoring) -> Option<&ScoringSummary> {
        self.summaries.iter().find(|s| s.scoring == scoring)
    }

    /// The report as a text table: g* per combination and scoring, then one line per scoring.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<22} {:<10} {:<14} {:<10} {:>6} {:>7} {:>6} {:>8} {:>6}",
            "object", "task", "scoring", "L_grasp", "g*", "region", "pads", "d_task", "F"
        );
        for r in &self.results {
            let _ = writeln!(
                s,
                "{:<22} {:<10} {:<14} {:<10} {:>6} {:>7} {:>6} {:>8} {:>6}",
                r.object,
                r.task,
                r.scoring.name(),
                r.grasp_label,
                r.best.map_or("-".to_owned(), |b| format!("#{b}")),
                if r.in_region {
                    "yes"
                } else if r.contact_in_region {
                    "contact"
                } else {
                    "no"
                },
                r.pad_points,
                r.d_task
                    .map_or("-".to_owned(), |d| format!("{:.1}mm", d * 1000.0)),
                r.force.map_or("-".to_owned(), |f| format!("{f:.1}")),
            );
        }
        for m in &self.summaries {
            let _ = writeln!(
                s,
                "scoring {:<14} g* in the grasp region (pads) for {}/{} = {:.1} % (contact only {:.1} %), mean d_task {:.1} mm, min d_task {:.1} mm, {} without g*",
                m.scoring.name(),
                m.in_region,
                m.combinations,
                100.0 * m.in_region_share,
                100.0 * m.contact_in_region_share,
                1000.0 * m.mean_d_task_m,
                1000.0 * m.min_d_task_m,
                m.combinations - m.with_best
            );
        }
        let _ = writeln!(
            s,
            "(segmentation: {}, reasoner: {})",
            self.segmentation, self.reasoner
        );
        s
    }
}

/// Ranks `archive` with every scoring of `configs` for each answer, and checks g* against the
/// ground-truth weights of `object_name`'s tasks.
pub fn evaluate_best_grasps(
    object_name: &str,
    object: &Object,
    vocabulary: &Vocabulary,
    archive: &Archive,
    gt_object: &GtObject,
    tasks: &TaskRegions,
    answers: &[TaskParts],
    configs: &[ScoreConfig],
) -> Result<Vec<BestGraspResult>, EvalError> {
    let bad = |problem: String| EvalError::Prediction {
        object: object_name.to_owned(),
        problem,
    };
    let gt_of_point = gt_object.label_points(&object.points);
    let index = PointIndex::new(&object.points).ok_or_else(|| bad("no points".to_owned()))?;
    let hand = PandaHand::default();
    let mut out = Vec::new();
    for answer in answers {
        let weights = tasks
            .point_weights(gt_object, object_name, &answer.task, &gt_of_point)
            .ok_or_else(|| bad(format!("no ground truth for task {:?}", answer.task)))?;
        for config in configs {
            let ranking = score_archive(
                object,
                vocabulary,
                archive,
                &answer.grasp_label,
                &answer.task_label,
                config,
            )
            .map_err(|e| bad(format!("task {:?}: {e}", answer.task)))?;
            let best = ranking.best().cloned();
            let grasp = best
                .as_ref()
                .and_then(|b| archive.grasps.get(b.archive_index));
            let (in_region, contact_in_region, pad_points) = match grasp {
                Some(g) => {
                    let contact = weights[index.nearest(&g.contact).0] >= REGION_WEIGHT;
                    let pads = pad_footprint(&object.points, &index, g, &hand);
                    let in_region = if pads.is_empty() {
                        contact
                    } else {
                        pads.iter().all(|&i| weights[i] >= REGION_WEIGHT)
                    };
                    (in_region, contact, pads.len())
                }
                None => (false, false, 0),
            };
            out.push(BestGraspResult {
                object: object_name.to_owned(),
                task: answer.task.clone(),
                scoring: config.scoring,
                grasp_label: answer.grasp_label.clone(),
                task_label: answer.task_label.clone(),
                best: best.as_ref().map(|b| b.archive_index),
                in_region,
                contact_in_region,
                pad_points,
                d_task: best.as_ref().map(|b| b.d_task_m),
                force: grasp.map(|g| g.force_n),
            });
        }
    }
    Ok(out)
}

/// The g* evaluation over every object and task of `tasks` (or only the objects in `only`):
/// `prepare` gives an object (in the mesh frame of the ground truth), its segmentation and its
/// archive; the reasoner's answer (its majority over one run) picks L_grasp and L_task, and
/// each scoring of `scorings` (at the default gains) ranks the archive.
pub fn run_grasp_eval(
    parts: &super::PartRegions,
    tasks: &TaskRegions,
    only: &[String],
    segmentation: &str,
    reasoner: &dyn Reasoner,
    scorings: &[Scoring],
    mut prepare: impl FnMut(&str, &GtObject) -> Result<(Object, Vocabulary, Archive), String>,
) -> Result<GraspReport, EvalError> {
    tasks.check_against(parts, "the task regions")?;
    let configs: Vec<ScoreConfig> = scorings
        .iter()
        .map(|&s| ScoreConfig::with_scoring(s))
        .collect();
    let mut results = Vec::new();
    for (name, task_weights) in &tasks.objects {
        if !only.is_empty() && !only.contains(name) {
            continue;
        }
        let gt_object = &parts.objects[name];
        let (object, vocabulary, archive) =
            prepare(name, gt_object).map_err(|problem| EvalError::Prediction {
                object: name.clone(),
                problem,
            })?;
        let sizes = vocabulary.points_per_label();
        let mut answers = Vec::new();
        for task in task_weights.keys() {
            let summary = reason_runs(reasoner, name, task, &vocabulary.labels, &sizes, 1)
                .map_err(|e| EvalError::Prediction {
                    object: name.clone(),
                    problem: format!("task {task:?}: {e}"),
                })?;
            answers.push(summary.majority);
        }
        results.extend(evaluate_best_grasps(
            name,
            &object,
            &vocabulary,
            &archive,
            gt_object,
            tasks,
            &answers,
            &configs,
        )?);
    }
    Ok(GraspReport::new(
        segmentation,
        &reasoner.name(),
        scorings,
        results,
    ))
}
