//! `assets/panda_arm/panda_arm.json` describes exactly the model the planner uses.

use std::path::PathBuf;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::plan::collision::panda_arm_description;

fn asset() -> PathBuf {
    Catalogue::assets_dir()
        .expect("the bundled assets")
        .join("panda_arm/panda_arm.json")
}

#[test]
fn panda_arm_asset_matches_the_planner() {
    let text = std::fs::read_to_string(asset()).unwrap();
    let file: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut differences = Vec::new();
    compare("", &file, &panda_arm_description(), &mut differences);
    assert!(
        differences.is_empty(),
        "{differences:?}; regenerate with `cargo test --test plan_assets -- --ignored`"
    );
}

/// Structural comparison; numbers to 1e-12 (decimal text round trip).
fn compare(at: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if (x - y).abs() > 1e-12 * x.abs().max(1.0) {
                out.push(format!("{at}: {x} != {y}"));
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                compare(&format!("{at}[{i}]"), p, q, out);
            }
        }
        (Value::Object(x), Value::Object(y)) if x.len() == y.len() => {
            for (k, p) in x {
                match y.get(k) {
                    Some(q) => compare(&format!("{at}.{k}"), p, q, out),
                    None => out.push(format!("{at}.{k} missing")),
                }
            }
        }
        _ if a == b => {}
        _ => out.push(format!("{at}: {a} != {b}")),
    }
}

/// Writes the asset from the planner's model.
#[test]
#[ignore = "regenerates assets/panda_arm/panda_arm.json"]
fn write_panda_arm_asset() {
    let mut text = serde_json::to_string_pretty(&panda_arm_description()).unwrap();
    text.push('\n');
    tagrasp_pipeline::write_atomic(&asset(), text.as_bytes()).unwrap();
}
