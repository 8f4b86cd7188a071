//! Joint-space planning pieces on their own: RRT-Connect around an obstacle in joint space,
//! shortcut smoothing, and the trapezoidal time parametrisation.

use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;
use tagrasp_pipeline::plan::kinematics::{Joints, Q_HOME, VELOCITY_MAX};
use tagrasp_pipeline::plan::path::time_parametrise;
use tagrasp_pipeline::plan::rrt::{self, RrtConfig};

/// A wall in joint space: joint 1 may cross [-0.3, 0.3] only while joint 2 is above 0.8.
fn free(q: &Joints) -> bool {
    q[0].abs() > 0.3 || q[1] > 0.8
}

#[test]
fn rrt_connect_goes_around_a_joint_space_wall() {
    let start: Joints = [-1.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.0];
    let goal: Joints = [1.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.0];
    let cfg = RrtConfig::default();
    let mut count = 0usize;
    let mut check = |q: &Joints| {
        count += 1;
        free(q)
    };
    assert!(!rrt::segment_free(
        &start,
        &goal,
        cfg.resolution_rad,
        &mut check
    ));
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let path = rrt::rrt_connect(&start, &goal, &cfg, &mut rng, &mut check).expect("a path");
    assert_eq!(path[0], start);
    assert_eq!(*path.last().unwrap(), goal);
    let smooth = rrt::shortcut(&path, &cfg, &mut rng, &mut check);
    assert!(smooth.len() <= path.len());
    assert!(rrt::path_length(&smooth) <= rrt::path_length(&path) + 1e-12);
    for p in [&path, &smooth] {
        for w in p.windows(2) {
            assert!(rrt::segment_free(&w[0], &w[1], 0.002, &mut |q: &Joints| {
                free(q)
            }));
        }
        assert!(
            p.iter().any(|q| q[1] > 0.8),
            "the path must pass over the wall"
        );
    }
    assert!(count > 0);
    // Same seed, same path.
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let again = rrt::rrt_connect(&start, &goal, &cfg, &mut rng, &mut |q: &Joints| free(q)).unwrap();
    assert_eq!(again, path);
}

#[test]
fn rrt_connect_gives_up_when_the_goal_is_walled_in() {
    let start: Joints = [-1.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.0];
    let goal: Joints = [1.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.0];
    let cfg = RrtConfig {
        max_iterations: 200,
        ..RrtConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // Joint 1 may not pass 0.3 rad: the goal (at 1.0) is out of reach of the start's side, and the
    // goal itself is the only free configuration on its side.
    let mut walled = |q: &Joints| q[0] < 0.3 || *q == goal;
    let found = rrt::rrt_connect(&start, &goal, &cfg, &mut rng, &mut walled);
    assert!(found.is_none());
}

#[test]
fn trapezoidal_timing_respects_the_limits() {
    let a = Q_HOME;
    let mut b = Q_HOME;
    b[0] += 1.5;
    b[4] -= 0.5;
    let path = [a, rrt::interpolate(&a, &b, 0.3), b];
    let scale = 0.5;
    let timed = time_parametrise(&path, scale, 0.5, 0.05);
    assert_eq!(timed[0].0, 0.0);
    assert_eq!(timed[0].1, a);
    assert_eq!(timed.last().unwrap().1, b);
    // Joint 1 moves 1.5 rad at no more than half its limit: at least 1.5 / (0.5 * 2.175) s, plus
    // the acceleration ramps.
    let duration = timed.last().unwrap().0;
    assert!(duration > 1.5 / (scale * VELOCITY_MAX[0]), "{duration}");
    let mut peak = 0.0f64;
    for w in timed.windows(2) {
        let dt = w[1].0 - w[0].0;
        assert!(dt > 0.0);
        for j in 0..7 {
            peak = peak.max((w[1].1[j] - w[0].1[j]).abs() / dt / VELOCITY_MAX[j]);
        }
    }
    assert!(peak <= scale + 1e-9 && peak > 0.9 * scale, "peak {peak}");
    // The path's vertices are kept.
    assert!(timed.iter().any(|(_, q)| *q == path[1]));
    // Rest to rest: the first and last steps are slower than the cruise.
    let first_speed = (timed[1].1[0] - timed[0].1[0]).abs() / timed[1].0;
    assert!(first_speed < 0.5 * scale * VELOCITY_MAX[0]);
    assert_eq!(time_parametrise(&[a], 0.5, 0.5, 0.05), vec![(0.0, a)]);
    assert!(time_parametrise(&[], 0.5, 0.5, 0.05).is_empty());
}
