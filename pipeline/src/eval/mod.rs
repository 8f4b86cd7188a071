//! Evaluation against ground truth: part IoU, weighted IoU/precision/recall, binomial test.
//!
//! [`gt`] reads the formats of `gt/README.md`; [`metrics`] holds the formulas; this module puts
//! them together per object ([`evaluate_object`]) and over a set ([`EvalReport`]); [`grasp`]
//! checks g* of each scoring against the ground-truth grasp region ([`GraspReport`]). Which
//! segmentation and which reasoner produce the predictions is the caller's choice (the `eval`
//! command runs the pipeline, reads run folders, or uses the ground-truth parts as the
//! segmentation to measure the reasoner alone, see [`gt_vocabulary`]).

pub mod grasp;
pub mod gt;
pub mod metrics;

pub use grasp::{BestGraspResult, GraspReport, ScoringSummary, run_grasp_eval};
pub use gt::{GroundTruth, GtError, GtObject, PartRegions, TaskRegions, load_dir};
pub use metrics::{PartMatch, RegionMetrics, binomial_p_value, part_ious, weighted_region_metrics};

use crate::reason::{Reasoner, reason_runs};
use crate::{TaskParts, Vocabulary};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The result for one object-task combination.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CombinationResult {
    /// Object name.
    pub object: String,
    /// Task.
    pub task: String,
    /// L_grasp of the prediction.
    pub grasp_label: String,
    /// L_task of the prediction.
    pub task_label: String,
    /// Weighted IoU/precision/recall of the points of L_grasp.
    pub metrics: RegionMetrics,
    /// Points in the predicted region.
    pub predicted_points: usize,
    /// Runs of the reasoner averaged into `metrics` (1 for a deterministic reasoner).
    #[serde(default = "one")]
    pub runs: usize,
    /// Share of the runs that gave the majority answer (shown as the labels above).
    #[serde(default = "full")]
    pub agreement: f64,
}

fn one() -> usize {
    1
}

fn full() -> f64 {
    1.0
}

/// The segmentation quality of one object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectParts {
    /// Object name.
    pub object: String,
    /// Per ground-truth part, the best-matching label and its IoU.
    pub parts: Vec<PartMatch>,
    /// Mean of the part IoUs.
    pub mean_iou: f64,
}

/// Why an evaluation could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// Bad ground truth.
    #[error(transparent)]
    Gt(#[from] GtError),
    /// The prediction does not fit the points.
    #[error("{object}: {problem}")]
    Prediction {
        /// Object name.
        object: String,
        /// What is wrong.
        problem: String,
    },
    /// A preference file is unusable.
    #[error("{path}: {problem}")]
    Preferences {
        /// The file.
        path: String,
        /// What is wrong.
        problem: String,
    },
}

/// The segmentation given by the ground-truth parts: every point gets its ground-truth part;
/// parts without points are left out so that the result is a partition.
pub fn gt_vocabulary(gt_object: &GtObject, points: &[Point3<f32>]) -> Vocabulary {
    let point_part = gt_object.label_points(points);
    let mut counts = vec![0usize; gt_object.parts.len()];
    for &i in &point_part {
        counts[i] += 1;
    }
    let mut new_index = vec![u32::MAX; counts.len()];
    let mut labels = Vec::new();
    for (i, &c) in counts.iter().enumerate() {
        if c > 0 {
            new_index[i] = labels.len() as u32;
            labels.push(gt_object.parts[i].name.clone());
        }
    }
    Vocabulary {
        labels,
        point_label: point_part.iter().map(|&i| new_index[i]).collect(),
    }
}

/// Evaluates one object: the part IoUs of `vocabulary` against the ground-truth parts, and for
/// every `(task, answer)` the weighted metrics of the points of `answer.grasp_label`.
pub fn evaluate_object(
    object: &str,
    points: &[Point3<f32>],
    vocabulary: &Vocabulary,
    gt_object: &GtObject,
    tasks: &TaskRegions,
    answers: &[TaskParts],
) -> Result<(ObjectParts, Vec<CombinationResult>), EvalError> {
    let bad = |problem: String| EvalError::Prediction {
        object: object.to_owned(),
        problem,
    };
    vocabulary
        .validate(points.len())
        .map_err(|e| bad(e.to_string()))?;
    let gt_of_point = gt_object.label_points(points);
    let gt_names: Vec<String> = gt_object.parts.iter().map(|p| p.name.clone()).collect();
    let parts = part_ious(
        &gt_names,
        &gt_of_point,
        &vocabulary.labels,
        &vocabulary.point_label,
    );
    let mean_iou = if parts.is_empty() {
        0.0
    } else {
        parts.iter().map(|p| p.iou).sum::<f64>() / parts.len() as f64
    };
    let mut combos = Vec::new();
    for answer in answers {
        let weights = tasks
            .point_weights(gt_object, object, &answer.task, &gt_of_point)
            .ok_or_else(|| bad(format!("no ground truth for task {:?}", answer.task)))?;
        let li = vocabulary.index_of(&answer.grasp_label).ok_or_else(|| {
            bad(format!(
                "L_grasp {:?} is not a label of the segmentation",
                answer.grasp_label
            ))
        })?;
        let predicted: Vec<bool> = vocabulary.point_label.iter().map(|&l| l == li).collect();
        combos.push(CombinationResult {
            object: object.to_owned(),
            task: answer.task.clone(),
            grasp_label: answer.grasp_label.clone(),
            task_label: answer.task_label.clone(),
            metrics: weighted_region_metrics(&weights, &predicted),
            predicted_points: predicted.iter().filter(|&&p| p).count(),
            runs: 1,
            agreement: 1.0,
        });
    }
    Ok((
        ObjectParts {
            object: object.to_owned(),
            parts,
            mean_iou,
        },
        combos,
    ))
}

/// A preference file, `tagrasp-preferences/1`: how often participants chose g* out of `options`
/// alternatives (g*, the control grasps and "none"; the paper's study had 5), per combination.
///
/// ```json
/// {"format": "tagrasp-preferences/1", "options": 5,
///  "studies": [{"object": "mug", "task": "fill", "chose_best": 48, "responses": 55}]}
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Preferences {
    /// `"tagrasp-preferences/1"`.
    pub format: String,
    /// Number of alternatives a participant chose from (chance = 1 / options).
    pub options: u32,
    /// The studies.
    pub studies: Vec<PreferenceStudy>,
}

/// One preference study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PreferenceStudy {
    /// Object name.
    pub object: String,
    /// Task.
    pub task: String,
    /// Responses that chose g*.
    pub chose_best: u64,
    /// All responses.
    pub responses: u64,
}

/// The binomial test of one study (or of all pooled).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PreferenceResult {
    /// Object name (`"all"` when pooled).
    pub object: String,
    /// Task (`"all"` when pooled).
    pub task: String,
    /// Responses that chose g*.
    pub chose_best: u64,
    /// All responses.
    pub responses: u64,
    /// chose_best / responses.
    pub share: f64,
    /// Chance level 1 / options.
    pub chance: f64,
    /// One-sided exact binomial P[X >= chose_best] under chance.
    pub p_value: f64,
}

impl Preferences {
    /// Reads and checks a preference file.
    pub fn load(path: &Path) -> Result<Self, EvalError> {
        let err = |problem: String| EvalError::Preferences {
            path: path.display().to_string(),
            problem,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
        let prefs: Self =
            serde_json::from_str(&text).map_err(|e| err(format!("not valid JSON: {e}")))?;
        if prefs.format != "tagrasp-preferences/1" {
            return Err(err(format!(
                "format is {:?}, expected \"tagrasp-preferences/1\"",
                prefs.format
            )));
        }
        if prefs.options < 2 {
            return Err(err(format!(
                "options is {}, needs at least 2",
                prefs.options
            )));
        }
        for s in &prefs.studies {
            if s.chose_best > s.responses || s.responses == 0 {
                return Err(err(format!(
                    "{} / {}: chose_best {} of {} responses",
                    s.object, s.task, s.chose_best, s.responses
                )));
            }
        }
        Ok(prefs)
    }

    /// The binomial test per study, then pooled over all studies (last).
    pub fn test(&self) -> Vec<PreferenceResult> {
        let chance = 1.0 / f64::from(self.options.max(1));
        let result = |object: &str, task: &str, k: u64, n: u64| PreferenceResult {
            object: object.to_owned(),
            task: task.to_owned(),
            chose_best: k,
            responses: n,
            share: if n > 0 { k as f64 / n as f64 } else { 0.0 },
            chance,
            p_value: binomial_p_value(k, n, chance),
        };
        let mut out: Vec<PreferenceResult> = self
            .studies
            .iter()
            .map(|s| result(&s.object, &s.task, s.chose_best, s.responses))
            .collect();
        let k = self.studies.iter().map(|s| s.chose_best).sum();
        let n = self.studies.iter().map(|s| s.responses).sum();
        out.push(result("all", "all", k, n));
        out
    }
}

/// The report of an evaluation over a set of objects and tasks (`tagrasp-eval/1`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// `"tagrasp-eval/1"`.
    pub format: String,
    /// What made the segmentation (e.g. `"default"`, `"ground truth"`).
    pub segmentation: String,
    /// Which reasoner answered.
    pub reasoner: String,
    /// Every combination, sorted by object then task.
    pub combinations: Vec<CombinationResult>,
    /// Segmentation quality per object, sorted by object.
    pub objects: Vec<ObjectParts>,
    /// Mean weighted IoU/precision/recall over the combinations.
    pub mean: RegionMetrics,
    /// Mean of the objects' mean part IoU.
    pub mean_part_iou: f64,
    /// Binomial tests, when a preference file was given.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub preferences: Vec<PreferenceResult>,
    /// g* of each scoring against the grasp regions, when archives were ranked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasps: Option<GraspReport>,
}

impl EvalReport {
    /// Builds the report (sorting and averaging) from per-object results.
    pub fn new(
        segmentation: &str,
        reasoner: &str,
        mut objects: Vec<ObjectParts>,
        mut combinations: Vec<CombinationResult>,
    ) -> Self {
        objects.sort_by(|a, b| a.object.cmp(&b.object));
        combinations.sort_by(|a, b| (&a.object, &a.task).cmp(&(&b.object, &b.task)));
        let n = combinations.len().max(1) as f64;
        let mean = RegionMetrics {
            iou: combinations.iter().map(|c| c.metrics.iou).sum::<f64>() / n,
            precision: combinations
                .iter()
                .map(|c| c.metrics.precision)
                .sum::<f64>()
                / n,
            recall: combinations.iter().map(|c| c.metrics.recall).sum::<f64>() / n,
        };
        let mean_part_iou =
            objects.iter().map(|o| o.mean_iou).sum::<f64>() / objects.len().max(1) as f64;
        Self {
            format: "tagrasp-eval/1".to_owned(),
            segmentation: segmentation.to_owned(),
            reasoner: reasoner.to_owned(),
            combinations,
            objects,
            mean,
            mean_part_iou,
            preferences: Vec::new(),
            grasps: None,
        }
    }

    /// The report as a text table.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<14} {:<12} {:<16} {:<16} {:>6} {:>6} {:>6}",
            "object", "task", "L_grasp", "L_task", "IoU", "prec", "recall"
        );
        for c in &self.combinations {
            let _ = writeln!(
                s,
                "{:<14} {:<12} {:<16} {:<16} {:>6.3} {:>6.3} {:>6.3}",
                c.object,
                c.task,
                c.grasp_label,
                c.task_label,
                c.metrics.iou,
                c.metrics.precision,
                c.metrics.recall
            );
        }
        let _ = writeln!(
            s,
            "mean over {} combinations: weighted IoU {:.3}, precision {:.3}, recall {:.3}",
            self.combinations.len(),
            self.mean.iou,
            self.mean.precision,
            self.mean.recall
        );
        let mut by_object: BTreeMap<&str, Vec<String>> = BTreeMap::new();
        for o in &self.objects {
            for p in &o.parts {
                by_object.entry(&o.object).or_default().push(format!(
                    "{} ~ {} {:.3}",
                    p.gt_part,
                    p.best_label.as_deref().unwrap_or("-"),
                    p.iou
                ));
            }
        }
        for o in &self.objects {
            let _ = writeln!(
                s,
                "parts of {:<10} mean IoU {:.3}: {}",
                o.object,
                o.mean_iou,
                by_object
                    .get(o.object.as_str())
                    .map(|v| v.join(", "))
                    .unwrap_or_default()
            );
        }
        let _ = writeln!(
            s,
            "mean part IoU {:.3} (segmentation: {}, reasoner: {})",
            self.mean_part_iou, self.segmentation, self.reasoner
        );
        for p in &self.preferences {
            let _ = writeln!(
                s,
                "preference {} / {}: {} of {} chose g* ({:.1} %, chance {:.1} %), one-sided binomial p = {:.3e}",
                p.object,
                p.task,
                p.chose_best,
                p.responses,
                100.0 * p.share,
                100.0 * p.chance,
                p.p_value
            );
        }
        s
    }
}

/// Evaluates `reasoner` over every object and task of `tasks` (or only the objects in `only`,
/// when not empty). `prepare` gives an object's points (in the mesh frame of the ground truth)
/// and its segmentation; with `runs` > 1 the reasoner is asked that many times per combination
/// and the metrics are averaged over the runs (the paper's 10 runs), the majority answer shown.
pub fn run_eval(
    parts: &PartRegions,
    tasks: &TaskRegions,
    only: &[String],
    segmentation: &str,
    reasoner: &dyn Reasoner,
    runs: usize,
    mut prepare: impl FnMut(&str, &GtObject) -> Result<(Vec<Point3<f32>>, Vocabulary), String>,
) -> Result<EvalReport, EvalError> {
    tasks.check_against(parts, "the task regions")?;
    for name in only {
        if !tasks.objects.contains_key(name) {
            return Err(EvalError::Prediction {
                object: name.clone(),
                problem: format!(
                    "no ground truth for this object (known: {})",
                    tasks.objects.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            });
        }
    }
    let runs = runs.max(1);
    let mut objects = Vec::new();
    let mut combinations = Vec::new();
    for (name, task_weights) in &tasks.objects {
        if !only.is_empty() && !only.contains(name) {
            continue;
        }
        let gt_object = &parts.objects[name];
        let (points, vocabulary) =
            prepare(name, gt_object).map_err(|problem| EvalError::Prediction {
                object: name.clone(),
                problem,
            })?;
        let sizes = vocabulary.points_per_label();
        let mut per_run: Vec<Vec<CombinationResult>> = Vec::new();
        let mut summaries = Vec::new();
        for task in task_weights.keys() {
            let summary = reason_runs(reasoner, name, task, &vocabulary.labels, &sizes, runs)
                .map_err(|e| EvalError::Prediction {
                    object: name.clone(),
                    problem: format!("task {task:?}: {e}"),
                })?;
            summaries.push(summary);
        }
        let mut object_parts = None;
        for run in 0..runs {
            let answers: Vec<TaskParts> =
                summaries.iter().map(|s| s.answers[run].clone()).collect();
            let (o, c) = evaluate_object(name, &points, &vocabulary, gt_object, tasks, &answers)?;
            object_parts.get_or_insert(o);
            per_run.push(c);
        }
        for (t, summary) in summaries.iter().enumerate() {
            let mean = |f: fn(&RegionMetrics) -> f64| {
                per_run.iter().map(|c| f(&c[t].metrics)).sum::<f64>() / runs as f64
            };
            let first = &per_run[0][t];
            combinations.push(CombinationResult {
                object: name.clone(),
                task: first.task.clone(),
                grasp_label: summary.majority.grasp_label.clone(),
                task_label: summary.majority.task_label.clone(),
                metrics: RegionMetrics {
                    iou: mean(|m| m.iou),
                    precision: mean(|m| m.precision),
                    recall: mean(|m| m.recall),
                },
                predicted_points: first.predicted_points,
                runs,
                agreement: summary.agreement,
            });
        }
        objects.extend(object_parts);
    }
    Ok(EvalReport::new(
        segmentation,
        &reasoner.name(),
        objects,
        combinations,
    ))
}
