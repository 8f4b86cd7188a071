//! The `tagrasp` binary itself: its wiring, exit codes and messages for bad input, the model
//! server it is configured to use, Ctrl-C, and output folders written as one set.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod binary_support;

use binary_support::{assets, error_line, run, stderr, tagrasp};

/// Files under `dir`, relative, sorted.
fn files_in(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            if e.file_type().unwrap().is_dir() {
                stack.push(e.path());
            } else {
                out.push(e.path().strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

/// One request the model server received: the model named, the schema asked for, the key.
#[derive(Clone, Debug)]
struct Seen {
    model: String,
    schema: String,
    authorization: String,
}

/// An OpenAI-compatible server on loopback that answers every structured-output question with
/// values its schema allows (labels round-robin over the enum), and records what it was asked.
fn model_server() -> (String, Arc<Mutex<Vec<Seen>>>) {
    let server = tiny_http::Server::http("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", server.server_addr().to_ip().unwrap());
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = seen.clone();
    std::thread::spawn(move || {
        for mut request in server.incoming_requests() {
            let mut body = String::new();
            let _ = request.as_reader().read_to_string(&mut body);
            let authorization = request
                .headers()
                .iter()
                .find(|h| h.field.equiv("Authorization"))
                .map(|h| h.value.to_string())
                .unwrap_or_default();
            let v: serde_json::Value = serde_json::from_str(&body).unwrap_or_default();
            let format = &v["response_format"]["json_schema"];
            let schema_name = format["name"].as_str().unwrap_or_default().to_owned();
            let schema = &format["schema"]["properties"];
            let content = match schema_name.as_str() {
                "candidate_labels" => serde_json::json!({"labels": ["handle", "body", "rim"]}),
                "mask_labels" => {
                    let masks = &schema["labels"]["properties"];
                    let labels: serde_json::Map<String, serde_json::Value> = masks
                        .as_object()
                        .into_iter()
                        .flatten()
                        .enumerate()
                        .map(|(i, (k, p))| {
                            let options = p["enum"].as_array().cloned().unwrap_or_default();
                            (k.clone(), options[i % options.len()].clone())
                        })
                        .collect();
                    serde_json::json!({ "labels": labels })
                }
                "task_parts" => {
                    let options = schema["grasp_label"]["enum"]
                        .as_array()
                        .cloned()
                        .unwrap_or_default();
                    serde_json::json!({
                        "grasp_label": options[0],
                        "task_label": options[options.len() - 1],
                        "rationale": "from the test server",
                    })
                }
                _ => serde_json::json!({}),
            };
            log.lock().unwrap().push(Seen {
                model: v["model"].as_str().unwrap_or_default().to_owned(),
                schema: schema_name,
                authorization,
            });
            let reply = serde_json::json!({"choices": [{"index": 0, "message": {
                "role": "assistant", "content": content.to_string()}}]});
            let _ = request.respond(tiny_http::Response::from_string(reply.to_string()));
        }
    });
    (url, seen)
}

#[test]
fn the_labeler_and_the_reasoner_ask_the_configured_server_and_reuse_the_cache() {
    let (url, seen) = model_server();
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let run_once = |out: &Path| {
        run(tagrasp()
            .args([
                "run", "--object", "mug", "--task", "pour", "--until", "reason",
            ])
            .args([
                "--labeler",
                "openai",
                "--reasoner",
                "openai",
                "--view-size",
                "128",
            ])
            .arg("--out")
            .arg(out)
            .env("TAGRASP_LLM_BASE_URL", &url)
            .env("TAGRASP_LLM_MODEL", "local-small")
            .env("OPENAI_API_KEY", "local-key")
            .env("TAGRASP_CACHE_DIR", &cache))
    };
    let first = run_once(&tmp.path().join("a"));
    assert!(first.status.success(), "{}", stderr(&first));
    let asked = seen.lock().unwrap().clone();
    for schema in ["candidate_labels", "mask_labels", "task_parts"] {
        assert!(
            asked.iter().any(|s| s.schema == schema),
            "no {schema} request: {asked:?}"
        );
    }
    for s in &asked {
        assert_eq!(s.model, "local-small", "{asked:?}");
        assert_eq!(s.authorization, "Bearer local-key");
    }
    let task: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("a/task.json")).unwrap()).unwrap();
    assert_eq!(task["reasoner"], "openai:local-small", "{task}");
    assert!(
        cache.join("llm").read_dir().unwrap().count() >= 3,
        "the answers are cached in TAGRASP_CACHE_DIR"
    );
    assert!(
        !tmp.path().join("a/cache").exists(),
        "nothing is cached in the output folder"
    );
    // A second run is answered from the cache: the server is not asked again.
    let second = run_once(&tmp.path().join("b"));
    assert!(second.status.success(), "{}", stderr(&second));
    assert_eq!(seen.lock().unwrap().len(), asked.len());
    assert_eq!(
        std::fs::read(tmp.path().join("a/task.json")).unwrap(),
        std::fs::read(tmp.path().join("b/task.json")).unwrap()
    );
}

#[test]
fn a_missing_key_is_reported_once_before_any_stage() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = run(tagrasp()
        .args([
            "run",
            "--object",
            "mug",
            "--task",
            "pour",
            "--reasoner",
            "openai",
        ])
        .arg("--out")
        .arg(&out));
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    let line = error_line(&output);
    assert_eq!(line.matches("OPENAI_API_KEY").count(), 1, "{line}");
    assert!(!out.exists(), "nothing written: {:?}", files_in(tmp.path()));
}

#[test]
fn bad_inputs_fail_before_the_first_stage_with_one_short_line() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let long_task = "x".repeat(100_000);
    for (task, needle) in [
        ("", "the task is empty"),
        (long_task.as_str(), "longer than 200"),
    ] {
        let started = Instant::now();
        let output = run(tagrasp()
            .args(["run", "--object", "mug", "--task", task, "--out"])
            .arg(&out));
        assert_eq!(output.status.code(), Some(1));
        let line = error_line(&output);
        assert!(line.contains(needle), "{line}");
        assert!(line.len() < 400, "{} characters", line.len());
        assert!(started.elapsed() < Duration::from_secs(20));
    }
    // An output path that is a file is refused before anything runs, by run and by qd.
    let file = tmp.path().join("taken");
    std::fs::write(&file, "mine").unwrap();
    for args in [
        &["run", "--object", "mug", "--task", "pour"][..],
        &["qd", "--object", "mug", "--evals", "100000"][..],
    ] {
        let started = Instant::now();
        let output = run(tagrasp().args(args).arg("--out").arg(&file));
        assert_eq!(output.status.code(), Some(1), "{args:?}");
        let line = error_line(&output);
        assert!(
            line.contains("not a folder") && line.contains("taken"),
            "{line}"
        );
        assert!(started.elapsed() < Duration::from_secs(20), "{args:?}");
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    }
    assert!(!out.exists());
}

#[test]
fn an_archive_of_another_object_is_refused_unless_forced() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let mug_archive = assets().join("archives/mug.json");
    let output = run(tagrasp()
        .args(["run", "--object", "knife", "--task", "cut", "--archive"])
        .arg(&mug_archive)
        .arg("--out")
        .arg(&out));
    assert_eq!(output.status.code(), Some(1));
    let line = error_line(&output);
    assert!(
        line.contains("made for \"mug\"") && line.contains("--force-archive"),
        "{line}"
    );
    assert!(!out.exists());
    // An archive renamed to the knife still lies off the knife's surface.
    let mut renamed: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&mug_archive).unwrap()).unwrap();
    renamed["object"] = "knife".into();
    let renamed_path = tmp.path().join("renamed.json");
    std::fs::write(&renamed_path, renamed.to_string()).unwrap();
    let output = run(tagrasp()
        .args(["run", "--object", "knife", "--task", "cut", "--archive"])
        .arg(&renamed_path)
        .arg("--out")
        .arg(&out));
    assert_eq!(output.status.code(), Some(1));
    assert!(
        error_line(&output).contains("from the object's surface"),
        "{}",
        error_line(&output)
    );
    // Forced, it is used.
    let output = run(tagrasp()
        .args([
            "run", "--object", "knife", "--task", "cut", "--until", "score",
        ])
        .args(["--view-size", "128", "--force-archive", "--archive"])
        .arg(&mug_archive)
        .arg("--out")
        .arg(&out));
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(out.join("grasps.json").is_file());
}

#[test]
fn a_run_replaces_its_files_as_one_set_and_keeps_the_users_others() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join("task.json"), "stale").unwrap();
    let output = run(tagrasp()
        .args([
            "run", "--object", "mug", "--task", "pour", "--until", "reason",
        ])
        .args(["--view-size", "128", "--out"])
        .arg(&out));
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    let task = std::fs::read_to_string(out.join("task.json")).unwrap();
    assert!(task.contains("\"pour\""), "{task}");
    let beside: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(beside, ["run"], "no staging folder is left");
    assert!(
        files_in(&out).iter().all(|f| !f.contains(".tmp-")),
        "{:?}",
        files_in(&out)
    );
}

#[test]
fn run_until_qd_searches_the_archive_and_stops_before_the_score() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = run(tagrasp()
        .args(["run", "--object", "knife", "--task", "cut", "--until", "qd"])
        .args(["--evals", "100", "--view-size", "128", "--json", "--out"])
        .arg(&out));
    assert!(output.status.success(), "{}", stderr(&output));
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("stdout is the JSON summary ({e})"));
    assert_eq!(summary["until"], "qd");
    let stages: Vec<&str> = summary["timings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["stage"].as_str().unwrap())
        .collect();
    assert_eq!(stages, ["render", "segment", "reason", "qd"]);
    assert!(summary["best"].is_null(), "{summary}");
    let files = files_in(&out);
    for f in [
        "archive.json",
        "task.json",
        "segmentation.ply",
        "vocabulary.json",
    ] {
        assert!(files.iter().any(|x| x == f), "{f} missing from {files:?}");
    }
    assert!(!out.join("grasps.json").exists(), "{files:?}");
    let archive = tagrasp_pipeline::archive::json::read(&out.join("archive.json")).unwrap();
    assert_eq!(archive.evaluations, 100);
    assert_eq!(summary["grasps"], archive.grasps.len());
}

/// Starts a long `tagrasp qd` on the mug into `out`, waits until its search has begun, and
/// interrupts it `presses` times.
fn interrupted_qd(out: &Path, extra: &[&str], presses: usize) -> (Output, Duration) {
    let child = tagrasp()
        .args([
            "qd",
            "--object",
            "mug",
            "--evals",
            "10000000",
            "--threads",
            "1",
        ])
        .args(extra)
        .arg("--out")
        .arg(out)
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The search starts once the object is loaded; give it time to install its handler.
    std::thread::sleep(Duration::from_secs(6));
    let pressed = Instant::now();
    for _ in 0..presses {
        let status = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        std::thread::sleep(Duration::from_millis(150));
    }
    let output = child.wait_with_output().unwrap();
    (output, pressed.elapsed())
}

#[test]
fn ctrl_c_during_qd_exits_130_and_keeps_the_previous_archive() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("qd");
    std::fs::create_dir_all(&out).unwrap();
    for name in ["archive.json", "archive.npy", "archive.png"] {
        std::fs::write(out.join(name), "complete").unwrap();
    }
    let (output, _) = interrupted_qd(&out, &[], 1);
    assert_eq!(output.status.code(), Some(130), "{}", stderr(&output));
    assert!(
        error_line(&output).contains("previous files"),
        "{}",
        stderr(&output)
    );
    for name in ["archive.json", "archive.npy", "archive.png"] {
        assert_eq!(std::fs::read_to_string(out.join(name)).unwrap(), "complete");
    }
    // A second Ctrl-C stops at once, still without touching the files.
    let (output, took) = interrupted_qd(&out, &[], 2);
    assert_eq!(output.status.code(), Some(130), "{}", stderr(&output));
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert_eq!(
        std::fs::read_to_string(out.join("archive.json")).unwrap(),
        "complete"
    );
    // Asked to, it writes what it found (and still says it was interrupted); the staging
    // folder the second Ctrl-C left behind is gone.
    let (output, _) = interrupted_qd(&out, &["--keep-partial"], 1);
    assert_eq!(output.status.code(), Some(130), "{}", stderr(&output));
    let partial: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("archive.json")).unwrap()).unwrap();
    assert_eq!(partial["format"], "tagrasp-archive/1");
    assert!(partial["evaluations"].as_u64().unwrap() > 0);
    let beside: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(beside, ["qd"]);
}

#[test]
fn units_that_do_not_fit_name_the_unit_applied() {
    let output = run(tagrasp()
        .args(["render", "--object", "mug", "--units", "mm", "--out"])
        .arg(tempfile::tempdir().unwrap().path()));
    // The bundled objects are in metres: --units is refused for them.
    assert_eq!(output.status.code(), Some(1));
    assert!(
        error_line(&output).contains("--units mm"),
        "{}",
        error_line(&output)
    );
    let mesh = assets().join("ycb/025_mug.stl");
    let output = run(tagrasp()
        .args(["render", "--object", "mug", "--units", "mm", "--mesh"])
        .arg(&mesh)
        .arg("--out")
        .arg(tempfile::tempdir().unwrap().path()));
    assert_eq!(output.status.code(), Some(1));
    let line = error_line(&output);
    assert!(
        line.contains("read as millimetres") && line.contains("drop --units mm"),
        "{line}"
    );
}

#[test]
fn each_subcommand_runs_on_a_bundled_object_with_results_on_stdout() {
    let tmp = tempfile::tempdir().unwrap();
    let render = run(tagrasp()
        .args(["render", "--object", "knife", "--size", "64", "--out"])
        .arg(tmp.path().join("render")));
    assert!(render.status.success(), "{}", stderr(&render));
    assert!(
        files_in(&tmp.path().join("render"))
            .iter()
            .any(|f| f.ends_with(".png"))
    );
    let segment = run(tagrasp()
        .args(["segment", "--object", "knife", "--view-size", "64", "--out"])
        .arg(tmp.path().join("segment")));
    assert!(segment.status.success(), "{}", stderr(&segment));
    let stdout = String::from_utf8_lossy(&segment.stdout);
    assert!(stdout.contains("points"), "{stdout}");
    for f in ["segmentation.ply", "vocabulary.json"] {
        assert!(tmp.path().join("segment").join(f).is_file(), "{f}");
    }
    let qd = run(tagrasp()
        .args(["qd", "--object", "knife", "--evals", "200", "--out"])
        .arg(tmp.path().join("qd")));
    assert!(qd.status.success(), "{}", stderr(&qd));
    assert!(String::from_utf8_lossy(&qd.stdout).contains("200 evaluations"));
    for f in ["archive.json", "archive.npy", "archive.png"] {
        assert!(tmp.path().join("qd").join(f).is_file(), "{f}");
    }
    let planned = run(tagrasp()
        .args([
            "run", "--object", "mug", "--task", "pour", "--plan", "--json",
        ])
        .args(["--view-size", "128", "--archive"])
        .arg(assets().join("archives/mug.json"))
        .arg("--out")
        .arg(tmp.path().join("run")));
    assert!(planned.status.success(), "{}", stderr(&planned));
    let summary: serde_json::Value = serde_json::from_slice(&planned.stdout)
        .unwrap_or_else(|e| panic!("stdout is the JSON summary ({e})"));
    assert_eq!(summary["format"], "tagrasp-run/1");
    assert_eq!(summary["task_parts"]["grasp_label"], "handle");
    assert!(summary["best"]["archive_index"].is_u64(), "{summary}");
    assert!(summary["warnings"].as_array().unwrap().is_empty());
    for f in ["grasps.json", "task.json", "plan.json", "segmentation.ply"] {
        assert!(tmp.path().join("run").join(f).is_file(), "{f}");
    }
    let eval = run(tagrasp().args(["eval", "--json"]));
    assert!(eval.status.success(), "{}", stderr(&eval));
    let report: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert_eq!(report["format"], "tagrasp-eval/1", "{report}");
    // Every command's folder landed as one set: no staging folder is left beside them.
    let mut beside: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    beside.sort();
    assert_eq!(beside, ["qd", "render", "run", "segment"]);
    // Logs go to stderr without colour codes when it is not a terminal.
    for output in [&render, &segment, &qd, &planned, &eval] {
        assert!(!stderr(output).contains('\u{1b}'), "{}", stderr(output));
        assert!(!String::from_utf8_lossy(&output.stdout).contains('\u{1b}'));
    }
}

#[test]
fn an_unknown_task_is_a_warning_that_names_the_known_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let output = run(tagrasp()
        .args([
            "run", "--object", "knife", "--task", "juggle", "--until", "reason",
        ])
        .args(["--view-size", "128", "--json", "--out"])
        .arg(tmp.path().join("run")));
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("unknown task \"juggle\""),
        "{}",
        stderr(&output)
    );
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let warning = summary["warnings"][0].as_str().unwrap();
    assert!(
        warning.contains("hand over") && warning.contains("cut"),
        "{warning}"
    );
}

#[test]
fn help_texts_name_their_placeholders_and_defaults() {
    let help = run(tagrasp().args(["run", "--help"]));
    assert!(help.status.success());
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(text.contains("--object-xy <X,Y>"), "{text}");
    assert!(text.contains("[default: 0.5,0]"), "{text}");
    assert!(!text.contains("<X,Y> <X,Y>"), "{text}");
    assert!(text.contains("--llm-deadline-s <S>"), "{text}");
    assert!(text.contains("--force-archive"), "{text}");
    let help = run(tagrasp().args(["qd", "--help"]));
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(text.contains("--keep-partial"), "{text}");
    let bad = run(tagrasp().args(["run", "--object", "mug"]));
    assert_eq!(bad.status.code(), Some(2), "clap's usage error");
    assert!(stderr(&bad).contains("--task"), "{}", stderr(&bad));
    let unknown = run(tagrasp()
        .args(["run", "--object", "spork", "--task", "eat", "--out"])
        .arg(tempfile::tempdir().unwrap().path().join("x")));
    assert_eq!(unknown.status.code(), Some(1));
    assert!(
        error_line(&unknown).contains("spork"),
        "{}",
        error_line(&unknown)
    );
}

#[test]
fn the_object_placement_takes_one_x_comma_y_value() {
    for (value, needle) in [
        ("1", "1 numbers"),
        ("0.4,x", "X,Y in metres"),
        ("nan,0", "finite"),
    ] {
        let output = run(tagrasp()
            .args([
                "run",
                "--object",
                "mug",
                "--task",
                "pour",
                "--plan",
                "--object-xy",
                value,
            ])
            .arg("--out")
            .arg(tempfile::tempdir().unwrap().path().join("x")));
        assert_eq!(output.status.code(), Some(2), "{value}");
        assert!(
            stderr(&output).contains(needle),
            "{value}: {}",
            stderr(&output)
        );
    }
}
