//! `tagrasp batch` end to end: plan, run, resume after a kill, corrupt outputs run again, a bad
//! mesh recorded as failed while the rest goes on, and a real Slurm job array (3 shards, one
//! cancelled and resubmitted) whose index equals a local run's byte for byte.
//!
//! The Slurm test needs a cluster that answers (`bash scripts/slurm_local.sh start` starts one
//! on this machine; `bash scripts/test.sh` starts it around the tests). Without one it fails,
//! saying so, unless `TAGRASP_SKIP_SLURM=1`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod binary_support;

use binary_support::run;

/// A small QD budget: a job takes about a second, and its outputs are still a pure function of
/// its inputs.
const SETTINGS: [&str; 4] = ["--evals", "300", "--plan-tries", "3"];

/// The binary with info logs (one line per job) and none of the caller's Slurm array variables.
fn tagrasp() -> Command {
    let mut command = binary_support::tagrasp();
    command
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .env_remove("SLURM_CPUS_PER_TASK")
        .env("RUST_LOG", "info");
    command
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs `command` and returns its stdout; fails the test, with both streams, unless it succeeds.
fn ok(command: &mut Command) -> String {
    let out = command.output().expect("the command runs");
    assert!(
        out.status.success(),
        "{command:?} failed ({}):\n{}\n{}",
        out.status,
        text(&out.stdout),
        text(&out.stderr)
    );
    text(&out.stdout)
}

/// An objects file of bundled objects and their tasks, and any `(name, mesh)` file objects.
fn objects_file(dir: &Path, bundled: &[(&str, &[&str])], meshes: &[(&str, &Path)]) -> PathBuf {
    let mut objects: Vec<serde_json::Value> = bundled
        .iter()
        .map(|(name, tasks)| serde_json::json!({"name": name, "tasks": tasks}))
        .collect();
    for (name, mesh) in meshes {
        objects.push(serde_json::json!({
            "name": name, "mesh": mesh, "category": "bracket", "tasks": ["hand over"]
        }));
    }
    let path = dir.join("objects.json");
    let doc = serde_json::json!({"format": "tagrasp-batch-objects/1", "objects": objects});
    std::fs::write(&path, doc.to_string()).unwrap();
    path
}

fn plan(objects: &Path, ds: &Path) {
    ok(tagrasp()
        .args(["batch", "plan", "--objects"])
        .arg(objects)
        .arg("--out")
        .arg(ds)
        .args(SETTINGS));
}

/// `(done, failed, pending)` as `batch status` prints them.
fn counts(ds: &Path) -> (usize, usize, usize) {
    let out = ok(tagrasp().args(["batch", "status"]).arg(ds));
    let first = out.lines().next().unwrap_or_default().to_owned();
    let number = |word: &str| -> usize {
        let before = first
            .split(&format!(" {word}"))
            .next()
            .unwrap_or_else(|| panic!("no {word:?} in {first:?}"));
        before
            .rsplit(' ')
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no count of {word:?} in {first:?}"))
    };
    (number("done"), number("failed"), number("pending"))
}

/// The status records of `ds` that say done: path relative to `ds` and content.
fn done_records(ds: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let status = ds.join("status");
    let Ok(objects) = std::fs::read_dir(&status) else {
        return out;
    };
    for object in objects.flatten() {
        for record in std::fs::read_dir(object.path()).unwrap().flatten() {
            let content = std::fs::read_to_string(record.path()).unwrap_or_default();
            if content.contains("\"state\": \"done\"") {
                let rel = record
                    .path()
                    .strip_prefix(ds)
                    .unwrap()
                    .display()
                    .to_string();
                out.push((rel, content));
            }
        }
    }
    out.sort();
    out
}

fn merged_index(ds: &Path) -> String {
    ok(tagrasp().args(["batch", "merge"]).arg(ds));
    std::fs::read_to_string(ds.join("index.jsonl")).unwrap()
}

/// Waits until `done` holds, polling every 20 ms; fails with `what` and `diagnose()` after
/// `limit`.
fn wait_for(
    limit: Duration,
    what: &str,
    mut done: impl FnMut() -> bool,
    diagnose: impl Fn() -> String,
) {
    let start = Instant::now();
    while !done() {
        assert!(
            start.elapsed() < limit,
            "{what}: not after {limit:?}\n{}",
            diagnose()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_killed_run_resumes_and_corrupt_outputs_run_again() {
    let tmp = tempfile::tempdir().unwrap();
    let objects = objects_file(tmp.path(), &[("mug", &["pour", "hand over"])], &[]);
    let ds = tmp.path().join("ds");
    plan(&objects, &ds);
    assert_eq!(counts(&ds), (0, 0, 3));

    // Kill the run (SIGKILL) once the QD job is done, while a task job runs.
    let mut child = tagrasp()
        .args(["batch", "run"])
        .arg(&ds)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let qd_record = ds.join("status/mug/qd.json");
    wait_for(
        Duration::from_secs(120),
        "the QD job's status record",
        || qd_record.exists(),
        String::new,
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let (done, failed, pending) = counts(&ds);
    assert!(
        done >= 1 && failed == 0 && done + pending == 3,
        "{done} {failed} {pending}"
    );
    assert!(pending >= 1, "the run ended before it was killed");
    // A killed job leaves no result: its folder is absent or a whole earlier set.
    for task in ["pour", "hand-over"] {
        let result = ds.join("jobs/mug").join(task).join("result.json");
        assert!(!result.exists() || ds.join("status/mug").join(format!("{task}.json")).exists());
    }
    let before = done_records(&ds);

    let out = run(tagrasp().args(["batch", "run"]).arg(&ds));
    assert!(out.status.success(), "{}", text(&out.stderr));
    let log = text(&out.stderr);
    assert!(log.contains("mug/qd: done before, skipped"), "{log}");
    for record in &before {
        assert!(
            done_records(&ds).contains(record),
            "{} was run again",
            record.0
        );
    }
    assert_eq!(counts(&ds), (3, 0, 0));
    let index = merged_index(&ds);
    assert_eq!(index.lines().count(), 2, "{index}");
    for line in index.lines() {
        let line: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(line["object"], "mug");
        assert!(
            line["paths"]["grasps"]
                .as_str()
                .unwrap()
                .starts_with("jobs/mug/")
        );
        assert_eq!(line["paths"]["archive"], "jobs/mug/qd/archive.json");
    }
    assert!(
        !index.contains(&tmp.path().display().to_string()),
        "{index}"
    );

    // A truncated output and a result that is not JSON: both jobs run again, the rest not.
    std::fs::write(ds.join("jobs/mug/pour/grasps.json"), "{").unwrap();
    std::fs::write(ds.join("jobs/mug/hand-over/result.json"), "not json").unwrap();
    assert_eq!(counts(&ds), (1, 0, 2));
    let status = ok(tagrasp().args(["batch", "status"]).arg(&ds));
    assert!(status.contains("grasps.json: SHA-256 differs"), "{status}");
    let qd_before = std::fs::read_to_string(&qd_record).unwrap();
    let out = run(tagrasp().args(["batch", "run"]).arg(&ds));
    assert!(out.status.success(), "{}", text(&out.stderr));
    let log = text(&out.stderr);
    assert!(
        log.contains("mug/pour: its outputs do not check out"),
        "{log}"
    );
    assert!(
        log.contains("mug/hand-over: its outputs do not check out"),
        "{log}"
    );
    assert_eq!(std::fs::read_to_string(&qd_record).unwrap(), qd_before);
    assert_eq!(counts(&ds), (3, 0, 0));
    assert_eq!(
        merged_index(&ds),
        index,
        "a job run again gives the same outputs"
    );
}

#[test]
fn a_bad_mesh_is_recorded_as_failed_and_the_rest_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("broken.stl");
    std::fs::write(
        &bad,
        "solid broken\n  facet normal 0 0 1\n  nonsense\nendsolid\n",
    )
    .unwrap();
    let objects = objects_file(tmp.path(), &[("knife", &["cut"])], &[("broken", &bad)]);
    let ds = tmp.path().join("ds");
    plan(&objects, &ds);
    let out = run(tagrasp().args(["batch", "run"]).arg(&ds));
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let log = text(&out.stderr);
    let error = log
        .lines()
        .rev()
        .find(|l| l.starts_with("error: "))
        .unwrap_or_default();
    assert!(
        error.contains("2 of 4 jobs failed: broken/qd, broken/hand-over"),
        "{log}"
    );
    assert_eq!(counts(&ds), (2, 2, 0));
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ds.join("status/broken/qd.json")).unwrap())
            .unwrap();
    assert_eq!(record["state"], "failed");
    let message = record["error"].as_str().unwrap();
    assert!(message.contains("broken.stl"), "{message}");
    let task_record = std::fs::read_to_string(ds.join("status/broken/hand-over.json")).unwrap();
    assert!(
        task_record.contains("broken/qd has no usable archive"),
        "{task_record}"
    );

    // The merge indexes what is done, lists the failures, and says the dataset is incomplete.
    let out = run(tagrasp().args(["batch", "merge"]).arg(&ds));
    assert_eq!(out.status.code(), Some(1));
    let index = std::fs::read_to_string(ds.join("index.jsonl")).unwrap();
    assert_eq!(index.lines().count(), 1);
    assert!(index.contains("\"task\":\"cut\""), "{index}");
    let summary = std::fs::read_to_string(ds.join("summary.md")).unwrap();
    assert!(
        summary.contains("4 jobs: 2 done, 2 failed, 0 pending."),
        "{summary}"
    );
    assert!(summary.contains("| broken | hand over |"), "{summary}");
    assert!(
        summary.contains("## Failed") && summary.contains("`broken/qd`"),
        "{summary}"
    );
}

#[test]
fn bad_arguments_are_one_line_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let objects = objects_file(tmp.path(), &[("mug", &["pour"])], &[]);
    let ds = tmp.path().join("ds");
    plan(&objects, &ds);
    for (args, expected) in [
        (vec!["--shard", "3/3"], "give I/N with 0 <= I < N"),
        (vec!["--shard", "auto"], "SLURM_ARRAY_TASK_ID"),
    ] {
        let out = run(tagrasp().args(["batch", "run"]).arg(&ds).args(&args));
        assert_eq!(out.status.code(), Some(1));
        let log = text(&out.stderr);
        assert!(log.contains(expected), "{args:?}: {log}");
    }
    let out = run(tagrasp()
        .args(["batch", "status"])
        .arg(tmp.path().join("nothing")));
    assert!(
        text(&out.stderr).contains("batch plan"),
        "{}",
        text(&out.stderr)
    );
    // A Slurm script for the dataset: an array of 2 and a merge that waits for it.
    let command = ok(tagrasp()
        .args(["batch", "slurm"])
        .arg(&ds)
        .args(["--shards", "2", "--cpus", "2", "--time", "00:10:00"]));
    assert!(command.trim().starts_with("bash ") && command.trim().ends_with("submit.sh"));
    let shards = std::fs::read_to_string(ds.join("slurm/shards.sbatch")).unwrap();
    assert!(shards.contains("#SBATCH --array=0-1"), "{shards}");
    let submit = std::fs::read_to_string(ds.join("slurm/submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:"), "{submit}");
}

/// Why the Slurm test cannot run here, when it cannot: `sbatch` missing or the cluster silent.
fn slurm_missing() -> Option<String> {
    let hint = "start the local cluster (bash scripts/slurm_local.sh start, then export the \
                SLURM_CONF it prints) or run the tests with bash scripts/test.sh; \
                TAGRASP_SKIP_SLURM=1 skips this test";
    let on_path = std::env::var_os("PATH")
        .is_some_and(|path| std::env::split_paths(&path).any(|d| d.join("sbatch").is_file()));
    if !on_path {
        return Some(format!("sbatch is not on PATH: {hint}"));
    }
    match Command::new("sbatch").arg("--version").output() {
        Ok(out) if out.status.success() => {}
        Ok(out) => {
            let why = text(&out.stderr);
            let why = why.lines().last().unwrap_or_default().trim().to_owned();
            return Some(format!(
                "sbatch finds no cluster configuration (SLURM_CONF={:?}: {why}): {hint}",
                std::env::var("SLURM_CONF").unwrap_or_default()
            ));
        }
        Err(e) => return Some(format!("cannot run sbatch ({e}): {hint}")),
    }
    let sinfo = Command::new("timeout")
        .args(["20", "sinfo", "--noheader", "--responding", "-o", "%t"])
        .output();
    match sinfo {
        Ok(out)
            if out.status.success()
                && text(&out.stdout)
                    .lines()
                    .any(|l| ["idle", "mix", "alloc"].contains(&l.trim())) =>
        {
            None
        }
        Ok(out) => Some(format!(
            "the Slurm cluster does not answer or has no node up (sinfo: {} {}): {hint}",
            text(&out.stdout).trim(),
            text(&out.stderr).trim()
        )),
        Err(e) => Some(format!("cannot run sinfo ({e}): {hint}")),
    }
}

/// `(array task, state)` of the job's tasks still in the queue, e.g. `("12_1", "RUNNING")`.
fn queue(job: &str) -> Vec<(String, String)> {
    let out = Command::new("squeue")
        .args(["--noheader", "-j", job, "-o", "%i %T"])
        .output()
        .expect("squeue runs");
    text(&out.stdout)
        .lines()
        .filter_map(|l| {
            let (id, state) = l.trim().split_once(' ')?;
            Some((id.to_owned(), state.trim().to_owned()))
        })
        .collect()
}

/// The job ids in `sbatch --parsable`'s answer.
fn job_id(answer: &str) -> String {
    answer
        .trim()
        .split(';')
        .next()
        .unwrap_or_default()
        .to_owned()
}

/// Every log of the dataset's Slurm jobs, for a failure's message.
fn slurm_logs(ds: &Path) -> String {
    let mut out = String::new();
    if let Ok(entries) = std::fs::read_dir(ds.join("slurm/logs")) {
        for e in entries.flatten() {
            let content = std::fs::read_to_string(e.path()).unwrap_or_default();
            let tail: Vec<&str> = content.lines().rev().take(15).collect();
            out.push_str(&format!("--- {}\n", e.path().display()));
            for l in tail.iter().rev() {
                out.push_str(l);
                out.push('\n');
            }
        }
    }
    let squeue = Command::new("squeue").output().map(|o| text(&o.stdout));
    out.push_str(&format!("--- squeue\n{}", squeue.unwrap_or_default()));
    out
}

/// The Slurm test's objects and tasks: shard `k` of 3 runs object `k`.
const SLURM_OBJECTS: [(&str, [&str; 2]); 3] = [
    ("mug", ["pour", "hand over"]),
    ("knife", ["cut", "hand over"]),
    ("spatula", ["flip", "hand over"]),
];

#[test]
fn a_slurm_array_gives_the_local_index_and_resumes_after_scancel() {
    if std::env::var("TAGRASP_SKIP_SLURM").is_ok_and(|v| v == "1") {
        eprintln!("TAGRASP_SKIP_SLURM=1: the Slurm test is skipped");
        return;
    }
    if let Some(why) = slurm_missing() {
        panic!("{why}");
    }
    let start = Instant::now();
    let tmp = tempfile::tempdir().unwrap();
    let bundled: Vec<(&str, &[&str])> = SLURM_OBJECTS
        .iter()
        .map(|(object, tasks)| (*object, &tasks[..]))
        .collect();
    let objects = objects_file(tmp.path(), &bundled, &[]);
    let local = tmp.path().join("local");
    plan(&objects, &local);
    ok(tagrasp().args(["batch", "run"]).arg(&local));
    let local_index = merged_index(&local);
    assert_eq!(local_index.lines().count(), 6, "{local_index}");
    let local_s = start.elapsed().as_secs_f64();

    let ds = tmp.path().join("slurm");
    plan(&objects, &ds);
    let submit = ok(tagrasp()
        .args(["batch", "slurm"])
        .arg(&ds)
        .args(["--shards", "3", "--cpus", "1"]));
    assert!(submit.trim().ends_with("submit.sh"), "{submit}");

    // The array alone; cancel a shard once its QD job is done and while a task job runs.
    let array = job_id(&ok(Command::new("sbatch")
        .arg("--parsable")
        .arg(ds.join("slurm/shards.sbatch"))));
    let mut cancelled = None;
    wait_for(
        Duration::from_secs(180),
        "a running shard with its QD job done",
        || {
            for (id, state) in queue(&array) {
                let Some(index) = id.strip_prefix(&format!("{array}_")) else {
                    continue;
                };
                let Ok(index) = index.parse::<usize>() else {
                    continue;
                };
                let (object, tasks) = SLURM_OBJECTS[index];
                let qd_done = ds.join(format!("status/{object}/qd.json")).exists();
                let tasks_done = tasks.iter().all(|t| {
                    let folder = t.replace(' ', "-");
                    ds.join(format!("status/{object}/{folder}.json")).exists()
                });
                if state == "RUNNING" && qd_done && !tasks_done {
                    ok(Command::new("scancel").arg(&id));
                    cancelled = Some(object);
                    return true;
                }
            }
            false
        },
        || slurm_logs(&ds),
    );
    let cancelled = cancelled.unwrap();
    wait_for(
        Duration::from_secs(240),
        "the array's end",
        || queue(&array).is_empty(),
        || slurm_logs(&ds),
    );
    let (done, failed, pending) = counts(&ds);
    assert_eq!(failed, 0, "{}", slurm_logs(&ds));
    assert!(
        pending >= 1 && done >= 1,
        "{cancelled}'s shard was cancelled: {done} done, {pending} pending"
    );
    let finished = done_records(&ds);

    // Resubmit the array with its merge job (afterok), as `batch slurm` printed.
    let answer = ok(Command::new("bash").arg(ds.join("slurm/submit.sh")));
    let (shards, merge) = answer
        .trim()
        .strip_prefix("shards ")
        .and_then(|rest| rest.split_once(", merge "))
        .map(|(a, b)| (a.to_owned(), b.to_owned()))
        .unwrap_or_else(|| panic!("submit.sh said {answer:?}"));
    wait_for(
        Duration::from_secs(240),
        "the resubmitted array and its merge job",
        || queue(&shards).is_empty() && queue(&merge).is_empty(),
        || slurm_logs(&ds),
    );
    let index = std::fs::read_to_string(ds.join("index.jsonl"))
        .unwrap_or_else(|e| panic!("no index after the merge job ({e}):\n{}", slurm_logs(&ds)));
    for record in &finished {
        assert!(
            done_records(&ds).contains(record),
            "{} was run again:\n{}",
            record.0,
            slurm_logs(&ds)
        );
    }
    assert_eq!(counts(&ds), (9, 0, 0));
    assert_eq!(
        index, local_index,
        "the Slurm run's index differs from the local run's"
    );
    eprintln!(
        "local run {local_s:.1} s, Slurm part {:.1} s",
        start.elapsed().as_secs_f64() - local_s
    );
}
