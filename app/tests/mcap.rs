//! `tagrasp run --mcap` and `tagrasp export --mcap`: the MCAP file read back by the Python `mcap`
//! package (`scripts/check_mcap.py`, a reader tagrasp did not write) against the run's files;
//! no file without the flag; a bad path refused before the run, naming the file.
//!
//! Needs `python3` with the `mcap` package (`pip install --user mcap`, which `scripts/setup.sh`
//! runs); without them the round trip fails and says so.

use std::path::{Path, PathBuf};
use std::process::Command;

mod binary_support;

use binary_support::{repo_root, run, stderr, tagrasp};

/// `tagrasp run` on the bundled mug with its bundled archive and a plan, small views.
fn planned_run(out: &Path) -> Command {
    let mut command = tagrasp();
    command
        .args(["run", "--object", "mug", "--task", "pour", "--plan"])
        .args(["--object-xy", "0.45,0.1", "--object-yaw-deg", "180"])
        .args(["--view-size", "128", "--archive"])
        .arg(repo_root().join("assets/archives/mug.json"))
        .arg("--out")
        .arg(out);
    command
}

/// Runs `scripts/check_mcap.py FILE RUN_DIR` and returns its stdout; panics with its report
/// when the check fails, python3 is missing or the `mcap` package is not installed.
fn check_mcap(file: &Path, run_dir: &Path) -> String {
    let output = Command::new("python3")
        .arg(repo_root().join("scripts/check_mcap.py"))
        .arg(file)
        .arg(run_dir)
        .output()
        .unwrap_or_else(|e| {
            panic!("python3 is needed to read the MCAP file back ({e}); install Python 3 and `pip install --user mcap`")
        });
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    match output.status.code() {
        Some(0) => text,
        Some(2) => panic!(
            "the Python mcap package is missing: run `pip install --user mcap` (scripts/setup.sh does): {text}"
        ),
        _ => panic!(
            "check_mcap.py found problems in {}:\n{text}",
            file.display()
        ),
    }
}

/// Files under `dir` whose name ends in `.mcap` or holds `.mcap.tmp`, recursively.
fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let path = e.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.to_string_lossy().contains(".mcap") {
                out.push(path);
            }
        }
    }
    out
}

#[test]
fn a_run_and_its_export_read_back_by_the_python_mcap_reader() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let file = tmp.path().join("files/mug-pour.mcap");
    let output = run(planned_run(&out).arg("--mcap").arg(&file));
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stderr(&output).contains(&format!("wrote {}", file.display())),
        "{}",
        stderr(&output)
    );
    assert!(out.join("plan.json").is_file(), "the run planned");
    let report = check_mcap(&file, &out);
    assert!(report.contains("check_mcap: OK"), "{report}");
    assert!(report.contains("20000 points"), "{report}");
    assert!(report.contains("matches grasps.json"), "{report}");
    // No temporary file is left beside it.
    assert_eq!(mcap_files(tmp.path()), vec![file.clone()]);

    // The same run from its folder's files: the same check passes (no mesh in a run folder).
    let exported = tmp.path().join("exported.mcap");
    let export = run(tagrasp()
        .args(["export", "--run"])
        .arg(&out)
        .arg("--mcap")
        .arg(&exported));
    assert!(export.status.success(), "{}", stderr(&export));
    let report = check_mcap(&exported, &out);
    assert!(report.contains("check_mcap: OK"), "{report}");
    let from_run = std::fs::read(&file).unwrap();
    let from_folder = std::fs::read(&exported).unwrap();
    assert!(
        from_folder.len() < from_run.len(),
        "the run's file has the mesh ({} bytes), the folder's has none ({})",
        from_run.len(),
        from_folder.len()
    );
    // With the object's mesh the folder's files give the run's file byte for byte.
    let with_mesh = tmp.path().join("with-mesh.mcap");
    let export = run(tagrasp()
        .args(["export", "--object", "mug", "--run"])
        .arg(&out)
        .arg("--mcap")
        .arg(&with_mesh));
    assert!(export.status.success(), "{}", stderr(&export));
    assert!(
        std::fs::read(&with_mesh).unwrap() == from_run,
        "export --object mug differs from the run's --mcap file"
    );
}

#[test]
fn a_run_without_mcap_writes_none() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = run(planned_run(&out).current_dir(tmp.path()));
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(out.join("grasps.json").is_file());
    assert_eq!(mcap_files(tmp.path()), Vec::<PathBuf>::new());
}

#[test]
fn a_bad_mcap_path_is_refused_before_the_run_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let plain = tmp.path().join("plain");
    std::fs::write(&plain, b"a file, not a folder").unwrap();
    let under_a_file = plain.join("run.mcap");
    for (path, needle) in [
        (under_a_file, format!("{} is not a folder", plain.display())),
        (tmp.path().to_path_buf(), "it is a folder".to_owned()),
    ] {
        let out = tmp.path().join("run");
        let output = run(planned_run(&out).arg("--mcap").arg(&path));
        assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
        let text = stderr(&output);
        assert!(
            text.contains(&format!("cannot write {}", path.display())),
            "{text}"
        );
        assert!(text.contains(&needle), "{text}");
        assert!(!out.exists(), "the run started: {text}");
    }
    // export: a folder that is not a run.
    let output = run(tagrasp()
        .args(["export", "--run"])
        .arg(tmp.path())
        .arg("--mcap")
        .arg(tmp.path().join("x.mcap")));
    assert_eq!(output.status.code(), Some(1));
    let text = stderr(&output);
    assert!(
        text.contains(&tmp.path().join("segmentation.ply").display().to_string()),
        "{text}"
    );
    assert!(!tmp.path().join("x.mcap").exists());
}
