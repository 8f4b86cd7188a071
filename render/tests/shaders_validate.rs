//! Every WGSL file in `shaders/` parses and validates with naga, without a GPU; a file the
//! renderer appends to another (`viewport_resolve.wgsl`) is validated as the module it is built
//! into (`tagrasp_render::viewport::shader_sources`).

use std::path::PathBuf;

fn shader_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shaders")
}

fn wgsl_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(shader_dir())
        .expect("shaders/ exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "wgsl"))
        .collect();
    files.sort();
    files
}

fn validate(source: &str) -> Result<naga::Module, String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| e.emit_to_string(source))?;
    Ok(module)
}

#[test]
fn every_wgsl_file_validates() {
    let files = wgsl_files();
    assert!(
        files.iter().any(|p| p.ends_with("splat_points.wgsl")),
        "the splat shader is among {files:?}"
    );
    let modules = tagrasp_render::viewport::shader_sources();
    let mut failures = Vec::new();
    for path in &files {
        let name = path.file_name().expect("a file name").to_string_lossy();
        let appended = format!("+ {name}");
        let source = match modules
            .iter()
            .find(|(module, _)| module.ends_with(&appended))
        {
            Some((_, source)) => source.clone(),
            None => std::fs::read_to_string(path).expect("readable shader"),
        };
        if let Err(e) = validate(&source) {
            failures.push(format!("{}:\n{e}", path.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "invalid shaders:\n{}",
        failures.join("\n")
    );
}

#[test]
fn splat_shader_has_the_entry_points_the_renderer_uses() {
    let module = validate(tagrasp_render::headless::SPLAT_SHADER_WGSL).expect("valid");
    let names: Vec<&str> = module
        .entry_points
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    assert!(
        names.contains(&"vs_splat") && names.contains(&"fs_splat"),
        "{names:?}"
    );
}

#[test]
fn the_validator_rejects_a_broken_shader() {
    // A type error (f32 returned as vec4) must be caught, or the test above proves nothing.
    let broken = "@fragment fn fs() -> @location(0) vec4<f32> { return 1.0; }";
    assert!(validate(broken).is_err());
}
