//! Every bundled archive fits the object it was searched on (`Archive::check_fits`): its name,
//! and every grasp's p_g between the pads on the object's surface. `tagrasp run --archive`
//! refuses an archive that does not.

use tagrasp_pipeline::archive::json;
use tagrasp_pipeline::catalogue::{Catalogue, resolve_object};
use tagrasp_pipeline::eval;
use tagrasp_pipeline::input::LoadOptions;

#[test]
fn every_bundled_archive_fits_its_object_and_no_other() {
    let assets = Catalogue::assets_dir().unwrap();
    let eval::GroundTruth { parts, .. } = eval::load_dir(&assets.join("gt")).unwrap();
    let opts = LoadOptions {
        num_points: 20_000,
        ..LoadOptions::default()
    };
    let mut checked = Vec::new();
    for entry in std::fs::read_dir(assets.join("archives"))
        .unwrap()
        .flatten()
    {
        let path = entry.path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        // Table I objects are in the catalogue; the development set's others by their mesh.
        let mesh = parts
            .objects
            .get(&name)
            .filter(|_| Catalogue::bundled().unwrap().find(&name).is_err())
            .map(|o| assets.join("ycb").join(&o.mesh));
        let object = resolve_object(&name, mesh.as_deref(), &opts).unwrap();
        let archive = json::read(&path).unwrap();
        assert_eq!(archive.check_fits(&object), Ok(()), "{}", path.display());
        checked.push((name, object, archive));
    }
    assert_eq!(checked.len(), 20, "12 Table I objects and 8 more");
    // The mug's archive does not fit the knife, even renamed.
    let mug = checked.iter().find(|c| c.0 == "mug").unwrap();
    let knife = checked.iter().find(|c| c.0 == "knife").unwrap();
    let mut renamed = mug.2.clone();
    renamed.object = "knife".into();
    assert!(renamed.check_fits(&knife.1).is_err());
}
