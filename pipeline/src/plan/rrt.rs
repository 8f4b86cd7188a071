//! Joint-space path planning: straight-segment checks at a fine resolution, RRT-Connect (Kuffner
//! and LaValle 2000) and random shortcut smoothing. Every random choice comes from the caller's
//! seeded generator, and the iteration limit (not a clock) bounds the search, so a plan is
//! reproducible.

use super::ik::{joint_distance2, random_configuration};
use super::kinematics::Joints;
use rand::Rng as _;
use rand_chacha::ChaCha8Rng;

/// Settings of the joint-space planner.
#[derive(Clone, Debug, PartialEq)]
pub struct RrtConfig {
    /// Iterations of RRT-Connect before giving up.
    pub max_iterations: usize,
    /// Largest joint-space step when a tree grows (rad, Euclidean over the joints).
    pub step_rad: f64,
    /// Largest change of any joint between two collision checks along a segment (rad).
    pub resolution_rad: f64,
    /// Shortcut attempts after a path is found.
    pub shortcut_iterations: usize,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self {
            max_iterations: 4000,
            step_rad: 0.3,
            resolution_rad: 0.01,
            shortcut_iterations: 150,
        }
    }
}

/// `a + (b - a) * s`.
pub fn interpolate(a: &Joints, b: &Joints, s: f64) -> Joints {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * s)
}

/// Whether the straight joint-space segment from `a` to `b` is free: `is_free` holds at `b` and at
/// points no more than `resolution_rad` apart in any joint (`a` itself is not re-checked).
pub fn segment_free(
    a: &Joints,
    b: &Joints,
    resolution_rad: f64,
    is_free: &mut impl FnMut(&Joints) -> bool,
) -> bool {
    let largest = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let steps = (largest / resolution_rad).ceil().max(1.0) as usize;
    (1..=steps).all(|k| is_free(&interpolate(a, b, k as f64 / steps as f64)))
}

struct Tree {
    nodes: Vec<Joints>,
    parents: Vec<usize>,
}

impl Tree {
    fn new(root: Joints) -> Self {
        Self {
            nodes: vec![root],
            parents: vec![0],
        }
    }

    fn nearest(&self, q: &Joints) -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, n) in self.nodes.iter().enumerate() {
            let d = joint_distance2(n, q);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    fn push(&mut self, q: Joints, parent: usize) -> usize {
        self.nodes.push(q);
        self.parents.push(parent);
        self.nodes.len() - 1
    }

    /// Root-to-node path.
    fn path_to(&self, mut i: usize) -> Vec<Joints> {
        let mut path = vec![self.nodes[i]];
        while i != 0 {
            i = self.parents[i];
            path.push(self.nodes[i]);
        }
        path.reverse();
        path
    }
}

enum Extend {
    Reached(usize),
    Advanced(usize),
    Trapped,
}

fn extend(
    tree: &mut Tree,
    target: &Joints,
    cfg: &RrtConfig,
    is_free: &mut impl FnMut(&Joints) -> bool,
) -> Extend {
    let near = tree.nearest(target);
    let from = tree.nodes[near];
    let distance = joint_distance2(&from, target).sqrt();
    let (to, reached) = if distance <= cfg.step_rad {
        (*target, true)
    } else {
        (interpolate(&from, target, cfg.step_rad / distance), false)
    };
    if !segment_free(&from, &to, cfg.resolution_rad, is_free) {
        return Extend::Trapped;
    }
    let id = tree.push(to, near);
    if reached {
        Extend::Reached(id)
    } else {
        Extend::Advanced(id)
    }
}

/// RRT-Connect from `start` to `goal` (both assumed free): a path of configurations whose
/// consecutive segments are free at `cfg.resolution_rad`, or `None` after `cfg.max_iterations`.
pub fn rrt_connect(
    start: &Joints,
    goal: &Joints,
    cfg: &RrtConfig,
    rng: &mut ChaCha8Rng,
    is_free: &mut impl FnMut(&Joints) -> bool,
) -> Option<Vec<Joints>> {
    let mut a = Tree::new(*start);
    let mut b = Tree::new(*goal);
    let mut a_is_start = true;
    for _ in 0..cfg.max_iterations {
        let sample = random_configuration(rng);
        let new_a = match extend(&mut a, &sample, cfg, is_free) {
            Extend::Trapped => None,
            Extend::Advanced(id) | Extend::Reached(id) => Some(id),
        };
        if let Some(new_a) = new_a {
            let target = a.nodes[new_a];
            loop {
                match extend(&mut b, &target, cfg, is_free) {
                    Extend::Advanced(_) => continue,
                    Extend::Trapped => break,
                    Extend::Reached(new_b) => {
                        let mut from_a = a.path_to(new_a);
                        let mut from_b = b.path_to(new_b);
                        from_b.pop();
                        from_b.reverse();
                        from_a.extend(from_b);
                        if !a_is_start {
                            from_a.reverse();
                        }
                        return Some(from_a);
                    }
                }
            }
        }
        std::mem::swap(&mut a, &mut b);
        a_is_start = !a_is_start;
    }
    None
}

/// Random shortcut smoothing: repeatedly joins two random points of the path by a straight
/// segment where that segment is free. Keeps the end points.
pub fn shortcut(
    path: &[Joints],
    cfg: &RrtConfig,
    rng: &mut ChaCha8Rng,
    is_free: &mut impl FnMut(&Joints) -> bool,
) -> Vec<Joints> {
    let mut path = path.to_vec();
    for _ in 0..cfg.shortcut_iterations {
        if path.len() < 3 {
            break;
        }
        let i = rng.random_range(0..path.len() - 2);
        let j = rng.random_range(i + 2..path.len());
        if segment_free(&path[i], &path[j], cfg.resolution_rad, is_free) {
            path.drain(i + 1..j);
        }
    }
    path
}

/// Joint-space length of a path (sum of Euclidean segment lengths, rad).
pub fn path_length(path: &[Joints]) -> f64 {
    path.windows(2)
        .map(|w| joint_distance2(&w[0], &w[1]).sqrt())
        .sum()
}
