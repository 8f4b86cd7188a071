//! The default segmenter and offline labeler on shapes built here (not in the repository's
//! meshes): each part is known by construction, so the split is checked point by point.

mod segment_support;

use segment_support::vocabulary_of;
use std::fmt::Write as _;
use tagrasp_pipeline::input::{LoadOptions, load_object};

/// The 12 triangles of an axis-aligned box from `lo` to `hi` (m).
fn box_triangles(lo: [f32; 3], hi: [f32; 3]) -> Vec<[[f32; 3]; 3]> {
    let corner = |i: usize| {
        [
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ]
    };
    // Faces as corner quads, counter-clockwise seen from outside.
    let faces = [
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ];
    faces
        .iter()
        .flat_map(|f| {
            [
                [corner(f[0]), corner(f[1]), corner(f[2])],
                [corner(f[0]), corner(f[2]), corner(f[3])],
            ]
        })
        .collect()
}

/// A closed cylinder about z of radius `r` from `z0` to `z1` (m), `n` sides.
fn cylinder_triangles(r: f32, z0: f32, z1: f32, n: usize) -> Vec<[[f32; 3]; 3]> {
    let at = |k: usize, z: f32| {
        let a = std::f32::consts::TAU * k as f32 / n as f32;
        [r * a.cos(), r * a.sin(), z]
    };
    (0..n)
        .flat_map(|k| {
            let (a0, a1, b0, b1) = (at(k, z0), at(k + 1, z0), at(k, z1), at(k + 1, z1));
            [
                [a0, a1, b1],
                [a0, b1, b0],
                [[0.0, 0.0, z0], a1, a0],
                [[0.0, 0.0, z1], b0, b1],
            ]
        })
        .collect()
}

/// Writes `triangles` as an ASCII STL and loads it as object `name` (20,000 points).
fn object_of(name: &str, triangles: &[[[f32; 3]; 3]]) -> tagrasp_pipeline::Object {
    let mut stl = String::from("solid shape\n");
    for t in triangles {
        stl.push_str(" facet normal 0 0 0\n  outer loop\n");
        for v in t {
            writeln!(stl, "   vertex {} {} {}", v[0], v[1], v[2]).unwrap();
        }
        stl.push_str("  endloop\n endfacet\n");
    }
    stl.push_str("endsolid shape\n");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("{name}.stl"));
    std::fs::write(&path, stl).unwrap();
    load_object(&path, name, &LoadOptions::default()).unwrap()
}

/// Share of the points that carry the label `want` gives for their position.
fn agreement<'a>(
    object: &tagrasp_pipeline::Object,
    vocabulary: &tagrasp_pipeline::Vocabulary,
    want: impl Fn(&nalgebra::Point3<f32>) -> &'a str,
) -> f32 {
    let right = object
        .points
        .iter()
        .zip(&vocabulary.point_label)
        .filter(|(p, l)| vocabulary.labels[**l as usize] == want(p))
        .count();
    right as f32 / object.points.len() as f32
}

/// Asserts that the vocabulary's labels are `expected` (sorted), showing the counts if not.
fn assert_labels(vocabulary: &tagrasp_pipeline::Vocabulary, expected: &[&str]) {
    let mut labels = vocabulary.labels.clone();
    labels.sort();
    assert_eq!(labels, expected, "{:?}", vocabulary.points_per_label());
}

#[test]
fn a_flat_wide_blade_on_a_thick_narrow_handle_is_split_at_the_step() {
    // A spatula: a 12 x 20 mm handle 140 mm long, then a 3 x 70 mm blade 90 mm long. The two
    // cross-sections have nearly the same area (240 vs 210 mm^2), so only width and thickness
    // apart show the step.
    let mm = 0.001;
    let mut triangles = box_triangles([-6.0 * mm, -10.0 * mm, 0.0], [6.0 * mm, 10.0 * mm, 0.14]);
    triangles.extend(box_triangles(
        [-1.5 * mm, -35.0 * mm, 0.14],
        [1.5 * mm, 35.0 * mm, 0.23],
    ));
    let object = object_of("spatula", &triangles);
    let vocabulary = vocabulary_of(&object);
    assert_labels(&vocabulary, &["handle", "head"]);
    let share = agreement(&object, &vocabulary, |p| {
        if p.z > 0.14 { "head" } else { "handle" }
    });
    assert!(share > 0.95, "{share}");
}

#[test]
fn a_bottle_is_labelled_body_below_its_neck() {
    // A 70 mm bottle 150 mm tall with a 24 mm neck 45 mm long: the long wide stretch is the
    // body, the short narrow one at the end is the top (cap or neck).
    let mut triangles = cylinder_triangles(0.035, 0.0, 0.15, 48);
    triangles.extend(cylinder_triangles(0.012, 0.15, 0.195, 24));
    let object = object_of("bottle", &triangles);
    let vocabulary = vocabulary_of(&object);
    assert_eq!(vocabulary.labels.len(), 2, "{:?}", vocabulary.labels);
    let top = vocabulary
        .labels
        .iter()
        .find(|l| *l != "body")
        .unwrap_or_else(|| panic!("no body among {:?}", vocabulary.labels));
    assert!(top == "cap" || top == "neck", "{top}");
    let share = agreement(&object, &vocabulary, |p| {
        if p.z > 0.15 { top.as_str() } else { "body" }
    });
    assert!(share > 0.95, "{share}");
}

/// A flat ring in the x-y plane centred at (`cx`, `cy`): radii `r_in` to `r_out`, `z` from
/// `z0` to `z1` (m), `n` sides.
fn ring_triangles(
    (cx, cy): (f32, f32),
    r_in: f32,
    r_out: f32,
    (z0, z1): (f32, f32),
    n: usize,
) -> Vec<[[f32; 3]; 3]> {
    let at = |k: usize, r: f32, z: f32| {
        let a = std::f32::consts::TAU * k as f32 / n as f32;
        [cx + r * a.cos(), cy + r * a.sin(), z]
    };
    (0..n)
        .flat_map(|k| {
            let (o0, o1) = (at(k, r_out, z0), at(k + 1, r_out, z0));
            let (o2, o3) = (at(k, r_out, z1), at(k + 1, r_out, z1));
            let (i0, i1) = (at(k, r_in, z0), at(k + 1, r_in, z0));
            let (i2, i3) = (at(k, r_in, z1), at(k + 1, r_in, z1));
            [
                [o0, o1, o3],
                [o0, o3, o2],
                [i0, i3, i1],
                [i0, i2, i3],
                [i0, i1, o1],
                [i0, o1, o0],
                [i2, o3, i3],
                [i2, o2, o3],
            ]
        })
        .collect()
}

#[test]
fn scissors_are_held_by_their_finger_loops() {
    // Two finger loops (22 mm holes) side by side, a neck to the pivot, and two thin blades:
    // the loops are wider and as flat as the blades, so only the holes say which is the handle.
    let mm = 0.001;
    let mut triangles = ring_triangles((0.0, 18.0 * mm), 11.0 * mm, 17.0 * mm, (0.0, 6.0 * mm), 32);
    triangles.extend(ring_triangles(
        (0.0, -18.0 * mm),
        11.0 * mm,
        17.0 * mm,
        (0.0, 6.0 * mm),
        32,
    ));
    triangles.extend(box_triangles(
        [17.0 * mm, -8.0 * mm, 0.0],
        [45.0 * mm, 8.0 * mm, 6.0 * mm],
    ));
    triangles.extend(box_triangles(
        [45.0 * mm, -7.0 * mm, 1.0 * mm],
        [135.0 * mm, 7.0 * mm, 3.0 * mm],
    ));
    triangles.extend(box_triangles(
        [45.0 * mm, -7.0 * mm, 3.0 * mm],
        [135.0 * mm, 7.0 * mm, 5.0 * mm],
    ));
    let object = object_of("scissors", &triangles);
    let vocabulary = vocabulary_of(&object);
    assert_labels(&vocabulary, &["blade", "handle"]);
    let label_at = |x_from: f32, x_to: f32| {
        let mut counts = std::collections::BTreeMap::<&str, usize>::new();
        for (p, l) in object.points.iter().zip(&vocabulary.point_label) {
            if p.x >= x_from && p.x < x_to {
                *counts
                    .entry(vocabulary.labels[*l as usize].as_str())
                    .or_default() += 1;
            }
        }
        counts
    };
    let loops = label_at(-1.0, 17.0 * mm);
    let blades = label_at(60.0 * mm, 1.0);
    let share = |c: &std::collections::BTreeMap<&str, usize>, l: &str| {
        c.get(l).copied().unwrap_or(0) as f32 / c.values().sum::<usize>().max(1) as f32
    };
    assert!(share(&loops, "handle") > 0.95, "loops {loops:?}");
    assert!(share(&blades, "blade") > 0.95, "blades {blades:?}");
}

#[test]
fn a_combination_spanner_has_a_head_at_both_ends() {
    // A ring end (18 mm hole) and an open end, 32 mm across, on either side of a 14 mm bar: the
    // two ends are one part, the bar between them another.
    let mm = 0.001;
    let mut triangles = ring_triangles((0.0, 0.0), 9.0 * mm, 16.0 * mm, (0.0, 8.0 * mm), 32);
    triangles.extend(box_triangles(
        [16.0 * mm, -7.0 * mm, 1.0 * mm],
        [160.0 * mm, 7.0 * mm, 7.0 * mm],
    ));
    triangles.extend(box_triangles(
        [160.0 * mm, -16.0 * mm, 0.0],
        [168.0 * mm, 16.0 * mm, 8.0 * mm],
    ));
    for y in [-16.0, 6.0] {
        triangles.extend(box_triangles(
            [168.0 * mm, y * mm, 0.0],
            [190.0 * mm, (y + 10.0) * mm, 8.0 * mm],
        ));
    }
    let object = object_of("spanner", &triangles);
    let vocabulary = vocabulary_of(&object);
    assert_labels(&vocabulary, &["handle", "head"]);
    let share = agreement(&object, &vocabulary, |p| {
        if p.x < 16.0 * mm || p.x > 160.0 * mm {
            "head"
        } else {
            "handle"
        }
    });
    assert!(share > 0.9, "{share}");
}
