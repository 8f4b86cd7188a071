//! Shards: a dataset's jobs split into `N` parts, `I` in `0..N`. The objects are dealt out in
//! manifest order (object `k` to shard `k mod N`) and every job goes with its object, so that an
//! object's QD archive is made in the shard that ranks its tasks. Every job is in exactly one
//! shard for any `N` (a shard may be empty when `N` exceeds the objects).

use super::{BatchError, Job, Manifest};
use std::str::FromStr;

/// Shard `index` of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which one, from 0.
    pub index: usize,
    /// How many.
    pub count: usize,
}

impl Default for Shard {
    /// The whole dataset: shard 0 of 1.
    fn default() -> Self {
        Self { index: 0, count: 1 }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = BatchError;

    /// `I/N` with `0 <= I < N`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || {
            BatchError::Settings(format!(
                "shard {text:?}: give I/N with 0 <= I < N (e.g. 0/4), or auto under Slurm"
            ))
        };
        let (i, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        Self::new(index, count).ok_or_else(bad)
    }
}

impl Shard {
    /// Shard `index` of `count`, when `index < count`.
    pub fn new(index: usize, count: usize) -> Option<Self> {
        (index < count).then_some(Self { index, count })
    }

    /// The shard of a Slurm array task, from `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`
    /// and `SLURM_ARRAY_TASK_MIN` (ids from `MIN`; 0 when unset) as `var` gives them.
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Result<Self, BatchError> {
        let number = |name: &str| -> Result<Option<usize>, BatchError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| {
                    BatchError::Settings(format!("{name}={v:?} is not a whole number"))
                }),
            }
        };
        let (Some(id), Some(count)) = (
            number("SLURM_ARRAY_TASK_ID")?,
            number("SLURM_ARRAY_TASK_COUNT")?,
        ) else {
            return Err(BatchError::Settings(
                "--shard auto needs SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (a Slurm job array, sbatch --array); give --shard I/N elsewhere".into(),
            ));
        };
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        id.checked_sub(min)
            .and_then(|index| Self::new(index, count))
            .ok_or_else(|| {
                BatchError::Settings(format!(
                    "SLURM_ARRAY_TASK_ID {id} is not one of {count} tasks from {min}: submit the array as --array=0-{}",
                    count.saturating_sub(1)
                ))
            })
    }

    /// Whether the object at `object_index` in the manifest is in this shard.
    pub fn holds_object(&self, object_index: usize) -> bool {
        object_index % self.count == self.index
    }

    /// This shard's jobs, in manifest order.
    pub fn jobs<'m>(&self, manifest: &'m Manifest) -> Vec<&'m Job> {
        manifest
            .jobs
            .iter()
            .filter(|job| {
                manifest
                    .objects
                    .iter()
                    .position(|o| o.name == job.object)
                    .is_some_and(|k| self.holds_object(k))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::super::{BatchSettings, JobKind, ObjectEntry};
    use super::*;
    use crate::input::LengthUnit;

    /// A manifest of `objects` objects with `k % 4` tasks each.
    fn manifest(objects: usize) -> Manifest {
        let mut m = Manifest {
            format: super::super::MANIFEST_FORMAT.into(),
            tagrasp_version: "test".into(),
            settings: BatchSettings::default(),
            objects: Vec::new(),
            jobs: Vec::new(),
        };
        for k in 0..objects {
            let name = format!("object{k}");
            let tasks: Vec<String> = (0..k % 4).map(|t| format!("task{t}")).collect();
            m.jobs.push(Job {
                id: format!("{name}/qd"),
                kind: JobKind::Qd,
                object: name.clone(),
                task: None,
                key: String::new(),
            });
            for t in &tasks {
                m.jobs.push(Job {
                    id: format!("{name}/{t}"),
                    kind: JobKind::Task,
                    object: name.clone(),
                    task: Some(t.clone()),
                    key: String::new(),
                });
            }
            m.objects.push(ObjectEntry {
                name,
                category: "mug".into(),
                mesh: None,
                units: LengthUnit::Metre,
                mass_kg: None,
                mesh_sha256: String::new(),
                tasks,
            });
        }
        m
    }

    #[test]
    fn every_job_is_in_exactly_one_shard_for_any_count() {
        for objects in [0, 1, 2, 3, 7, 40] {
            let m = manifest(objects);
            for count in 1..=50 {
                let mut seen = vec![0usize; m.jobs.len()];
                for index in 0..count {
                    let shard = Shard::new(index, count).unwrap();
                    for job in shard.jobs(&m) {
                        let at = m.jobs.iter().position(|j| j.id == job.id).unwrap();
                        seen[at] += 1;
                    }
                }
                assert!(
                    seen.iter().all(|&n| n == 1),
                    "{objects} objects, {count} shards: {seen:?}"
                );
            }
        }
    }

    #[test]
    fn an_objects_jobs_share_its_shard_and_shards_are_balanced() {
        let m = manifest(40);
        for count in 1..=12 {
            let sizes: Vec<usize> = (0..count)
                .map(|i| {
                    let shard = Shard::new(i, count).unwrap();
                    let jobs = shard.jobs(&m);
                    for job in &jobs {
                        let qd = job.qd_job_id();
                        assert!(jobs.iter().any(|j| j.id == qd), "{} without {qd}", job.id);
                    }
                    jobs.iter().filter(|j| j.kind == JobKind::Qd).count()
                })
                .collect();
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1, "objects per shard {sizes:?}");
        }
    }

    #[test]
    fn shards_parse_from_text_and_from_slurm() {
        assert_eq!(
            "2/5".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 5 }
        );
        for bad in ["5/5", "1", "-1/3", "a/b", "0/0"] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains("I/N"), "{bad}: {e}");
        }
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |name: &str| {
                pairs
                    .iter()
                    .find(|(k, _)| *k == name)
                    .map(|(_, v)| v.to_string())
            }
        };
        let slurm = Shard::from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]));
        assert_eq!(slurm.unwrap(), Shard { index: 2, count: 3 });
        let from_one = Shard::from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
        ]));
        assert_eq!(from_one.unwrap(), Shard { index: 2, count: 3 });
        let e = Shard::from_slurm(env(&[])).unwrap_err().to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_ID"), "{e}");
    }
}
