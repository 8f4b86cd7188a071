//! The arm plans the best reachable grasp of mug/pour (and of knife/cut, the knife turned so
//! that the best grasp any turn makes reachable comes from the arm's side) from the bundled
//! archives (`assets/archives/`, searched with the object on a table), through the offline
//! pipeline (`Pipeline::offline`): wgpu views, geometric segmenter, offline labeler and reasoner,
//! the default scoring, then the plan stage and `plan.json`.

use tagrasp_pipeline::archive::Archive;
use tagrasp_pipeline::catalogue::Catalogue;
use tagrasp_pipeline::input::LoadOptions;
use tagrasp_pipeline::plan::{ObjectPlacement, PlanConfig, plan_grasp, read_plan};
use tagrasp_pipeline::run::PlanSummary;
use tagrasp_pipeline::views::ViewOptions;
use tagrasp_pipeline::{
    AdapterPreference, GpuRenderer, Object, Pipeline, PipelineConfig, RunOutputs,
};

/// Plans the C(g,T) ranking of `name` for `task` with the object placed as `placement` says and
/// returns the plan summary, after checking the parts the offline reasoner chose.
fn plan_ranked(
    name: &str,
    task: &str,
    grasp_label: &str,
    placement: ObjectPlacement,
    reorder: impl Fn(&Object, &Archive, &PlanConfig, Vec<usize>) -> Vec<usize>,
) -> (PlanSummary, usize, Archive, tempfile::TempDir) {
    let catalogue = Catalogue::bundled().unwrap();
    let object = catalogue
        .load_object(name, &LoadOptions::default())
        .unwrap();
    let archive_path = Catalogue::assets_dir()
        .unwrap()
        .join("archives")
        .join(format!("{name}.json"));
    let archive = tagrasp_pipeline::archive::json::read(&archive_path).unwrap();
    let renderer = GpuRenderer::new(AdapterPreference::Cpu).unwrap();
    let pipeline = Pipeline::offline(PipelineConfig {
        views: ViewOptions::with_size(256),
        control_group: 0,
        plan: PlanConfig {
            placement,
            ..PlanConfig::default()
        },
        ..PipelineConfig::default()
    });
    let rendered = pipeline.render(&renderer.renderer, &object).unwrap();
    let vocabulary = pipeline.segment(&object, &rendered).unwrap().vocabulary;
    let parts = pipeline.reason(&object, &vocabulary, task).unwrap();
    assert_eq!(parts.grasp_label, grasp_label, "{parts:?}");
    let ranking = pipeline
        .score(&object, &vocabulary, &archive, &parts)
        .unwrap()
        .ranking;
    let best = ranking.best().expect("no grasp on L_grasp").archive_index;
    let ranked: Vec<usize> = ranking
        .entries
        .iter()
        .filter(|e| e.score > 0.0)
        .map(|e| e.archive_index)
        .take(pipeline.config().plan_tries)
        .collect();
    let ranked = reorder(&object, &archive, &pipeline.config().plan, ranked);
    let planned = pipeline.plan_ranked(&object, &archive, &ranked).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let plan_only = RunOutputs {
        plan: planned.plan,
        ..RunOutputs::default()
    };
    let files = pipeline.export(&plan_only, &object, dir.path()).unwrap();
    assert_eq!(files, vec![dir.path().join("plan.json")]);
    let summary = planned.summary;
    (summary, best, archive, dir)
}

/// Whether the arm reaches the archive's grasp `index` when it is planned on its own.
fn reachable_alone(object: &Object, archive: &Archive, cfg: &PlanConfig, index: usize) -> bool {
    let g = &archive.grasps[index];
    plan_grasp(object, &g.object_from_hand, g.width_m, cfg).is_ok()
}

/// Plans the ranking and checks that the grasp planned is the first one in rank order that
/// the arm reaches when planned alone, with its width and a full approach in `plan.json`;
/// returns its archive index.
fn plan_best(name: &str, task: &str, grasp_label: &str, placement: ObjectPlacement) -> usize {
    let first_reachable = std::cell::Cell::new(None);
    let (summary, _, archive, dir) = plan_ranked(
        name,
        task,
        grasp_label,
        placement,
        |object, archive, cfg, ranked| {
            let first = ranked
                .iter()
                .position(|&i| reachable_alone(object, archive, cfg, i));
            first_reachable.set(first.map(|rank| (rank, ranked[rank])));
            ranked
        },
    );
    let (rank, index) = first_reachable
        .get()
        .expect("none of the top-ranked grasps is reachable alone");
    assert_eq!(summary.planned_rank, Some(rank), "{summary:?}");
    assert_eq!(summary.planned_archive_index, Some(index));
    assert_eq!(summary.unreachable.len(), rank);
    let plan = read_plan(&dir.path().join("plan.json")).unwrap();
    assert!(
        plan.waypoints.len() >= 3,
        "{} waypoints",
        plan.waypoints.len()
    );
    let grasp = &archive.grasps[index];
    assert!((plan.grasp_width_m - grasp.width_m).abs() < 1e-6);
    index
}

#[test]
fn mug_pour_first_reachable_handle_grasp_is_planned() {
    // The top handle grasps of the bundled archive come from all around the handle; at the
    // default pose the arm reaches some of them only.
    plan_best("mug", "pour", "handle", ObjectPlacement::default());
}

#[test]
fn mug_pour_first_reachable_handle_grasp_is_planned_with_the_handle_towards_the_arm() {
    // The mug's handle lies along its +x; turned half a turn it points at the robot's base.
    let placement = ObjectPlacement {
        yaw_rad: std::f32::consts::PI,
        ..ObjectPlacement::default()
    };
    plan_best("mug", "pour", "handle", placement);
}

#[test]
fn unreachable_grasps_are_skipped_in_rank_order_with_their_reasons() {
    // The mug's top handle grasps, each planned alone first; those the arm cannot reach are put
    // in front, so the plan stage must skip every one of them, say why, and plan the next.
    let unreachable = std::cell::RefCell::new(Vec::new());
    let (summary, _, _, dir) = plan_ranked(
        "mug",
        "pour",
        "handle",
        ObjectPlacement::default(),
        |object, archive, cfg, ranked| {
            let (bad, good): (Vec<usize>, Vec<usize>) = ranked
                .into_iter()
                .partition(|&i| !reachable_alone(object, archive, cfg, i));
            assert!(
                !bad.is_empty() && !good.is_empty(),
                "the mug's handle grasps must include reachable and unreachable ones"
            );
            unreachable.borrow_mut().clone_from(&bad);
            bad.into_iter().chain(good).collect()
        },
    );
    let unreachable = unreachable.into_inner();
    assert_eq!(summary.planned_rank, Some(unreachable.len()), "{summary:?}");
    assert_eq!(summary.unreachable.len(), unreachable.len());
    for (rank, (skipped, index)) in summary.unreachable.iter().zip(&unreachable).enumerate() {
        assert_eq!(skipped.rank, rank);
        assert_eq!(skipped.archive_index, *index);
        assert!(!skipped.reason.is_empty());
    }
    assert!(read_plan(&dir.path().join("plan.json")).is_ok());
}

#[test]
fn knife_cut_is_planned_for_the_best_grasp_a_turn_of_the_knife_lets_the_arm_reach() {
    // The top grasps of knife/cut come at the handle from any side, also from beyond it
    // towards the robot's base, which the arm cannot do. Turned on the table as an operator
    // would place it for the task (the smallest turn, in steps of 30 degrees, at which the arm
    // reaches the best-ranked grasp that some turn lets it reach), the plan stage must plan
    // that grasp: every better one is out of reach at that turn too. (The bundled archive's
    // g* comes at the handle's end level with it, 1 cm above the table: no turn reaches it.)
    let ranked = std::cell::RefCell::new(Vec::new());
    let (_, best, archive, _) = plan_ranked(
        "knife",
        "cut",
        "handle",
        ObjectPlacement::default(),
        |_, _, _, r| {
            ranked.borrow_mut().clone_from(&r);
            r
        },
    );
    let ranked = ranked.into_inner();
    assert_eq!(ranked.first(), Some(&best));
    let object = Catalogue::bundled()
        .unwrap()
        .load_object("knife", &LoadOptions::default())
        .unwrap();
    let turns = [0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6].map(|k| ObjectPlacement {
        yaw_rad: (k as f32 * 30.0).to_radians(),
        ..ObjectPlacement::default()
    });
    let (index, placement) = ranked
        .iter()
        .find_map(|&index| {
            turns.iter().find_map(|placement| {
                let cfg = PlanConfig {
                    placement: placement.clone(),
                    ..PlanConfig::default()
                };
                reachable_alone(&object, &archive, &cfg, index).then(|| (index, placement.clone()))
            })
        })
        .expect("no turn of the knife lets the arm reach any of its best grasps for cut");
    let planned = plan_best("knife", "cut", "handle", placement);
    assert_eq!(planned, index);
}
