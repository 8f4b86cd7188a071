//! Inverse kinematics of the Panda's TCP: damped least squares within the joint limits, from the
//! current configuration and from several seeded random configurations; the solution nearest to
//! the current configuration wins.
//!
//! Each descent iterates `dq = J^T (J J^T + lambda^2 I)^-1 e + (I - J^+ J) k (q_ref - q)`, where `e`
//! is the 6-D pose error (position, and orientation as a rotation vector in the base frame), the
//! second term pulls the redundant degree of freedom towards the current configuration, and every
//! step is clamped into the joint limits.

use super::kinematics::{JOINT_COUNT, Joints, Q_MAX, Q_MIN, clamp_to_limits, forward, jacobian_of};
use nalgebra::{Isometry3, SMatrix, Vector3, Vector6};
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

/// Settings of the IK solver.
#[derive(Clone, Debug, PartialEq)]
pub struct IkConfig {
    /// Largest accepted position error of the TCP (m).
    pub position_tolerance_m: f64,
    /// Largest accepted orientation error of the TCP (rad).
    pub orientation_tolerance_rad: f64,
    /// Iterations per descent.
    pub max_iterations: usize,
    /// Random seed configurations tried besides the current one.
    pub random_seeds: usize,
    /// Seed of the random seed configurations.
    pub seed: u64,
    /// Damping `lambda` of the least-squares step.
    pub damping: f64,
    /// Largest joint change of one step (rad).
    pub max_step_rad: f64,
    /// Gain of the null-space pull towards the current configuration.
    pub null_space_gain: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            position_tolerance_m: 1e-3,
            orientation_tolerance_rad: 0.01,
            max_iterations: 150,
            random_seeds: 24,
            seed: 0,
            damping: 0.02,
            max_step_rad: 0.25,
            null_space_gain: 0.05,
        }
    }
}

/// Why IK found no configuration.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The target pose or the current configuration is not finite.
    #[error("the IK target or start configuration is not finite")]
    NonFinite,
    /// No seed converged within the joint limits; the best residual is reported.
    #[error(
        "pose unreachable within the joint limits (best residual {best_position_error_m:.4} m, \
         {best_orientation_error_rad:.4} rad)"
    )]
    Unreachable {
        /// The smallest position error reached (m).
        best_position_error_m: f64,
        /// The orientation error of that attempt (rad).
        best_orientation_error_rad: f64,
    },
}

/// A descent stops after this many iterations without a 0.1 % improvement of its error.
const STALL_ITERATIONS: usize = 20;

/// Position and orientation error of configuration `q` against `target` (TCP poses in the base
/// frame): the 6-D error vector.
fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// How far the TCP is from a target pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TcpError {
    /// Distance between the positions (m).
    pub position_m: f64,
    /// Angle between the orientations (rad).
    pub orientation_rad: f64,
}

/// The error of the TCP at `q` against `target`.
pub fn tcp_error(target: &Isometry3<f64>, q: &Joints) -> TcpError {
    let e = pose_error(target, &forward(q).base_from_tcp);
    TcpError {
        position_m: Vector3::new(e[0], e[1], e[2]).norm(),
        orientation_rad: Vector3::new(e[3], e[4], e[5]).norm(),
    }
}

/// One damped-least-squares descent from `start`; returns the final configuration and its
/// position and orientation errors. `reference` is where the null-space term pulls; at least
/// `min_iterations` steps are taken even when the pose is already within tolerance, so that the
/// pull acts.
pub fn descend(
    target: &Isometry3<f64>,
    start: &Joints,
    reference: &Joints,
    min_iterations: usize,
    cfg: &IkConfig,
) -> (Joints, f64, f64) {
    let mut q = clamp_to_limits(start);
    let lambda2 = cfg.damping * cfg.damping;
    let mut best = (q, f64::INFINITY, f64::INFINITY);
    let mut last_improvement = 0;
    for iteration in 0..cfg.max_iterations.max(min_iterations) {
        let frames = forward(&q);
        let e = pose_error(target, &frames.base_from_tcp);
        let ep = Vector3::new(e[0], e[1], e[2]).norm();
        let eo = Vector3::new(e[3], e[4], e[5]).norm();
        // Converge well inside the tolerance so that a solution survives f32 round trips.
        let converged =
            ep < cfg.position_tolerance_m * 0.1 && eo < cfg.orientation_tolerance_rad * 0.1;
        let score = ep + eo * 0.1;
        let best_score = best.1 + best.2 * 0.1;
        if score < best_score * (1.0 - 1e-3) {
            last_improvement = iteration;
        }
        if converged || score < best_score {
            best = (q, ep, eo);
        }
        if converged && iteration >= min_iterations {
            break;
        }
        // A descent stuck against the joint limits or in a local minimum: give up on this seed.
        if !converged && iteration - last_improvement > STALL_ITERATIONS {
            break;
        }
        let j = jacobian_of(&frames);
        let jjt = j * j.transpose() + SMatrix::<f64, 6, 6>::identity() * lambda2;
        let Some(jjt_inv) = jjt.try_inverse() else {
            break;
        };
        let j_pinv = j.transpose() * jjt_inv;
        let mut dq = j_pinv * e;
        if cfg.null_space_gain > 0.0 {
            let pull = SMatrix::<f64, JOINT_COUNT, 1>::from_fn(|i, _| {
                (reference[i] - q[i]) * cfg.null_space_gain
            });
            let null = SMatrix::<f64, JOINT_COUNT, JOINT_COUNT>::identity() - j_pinv * j;
            dq += null * pull;
        }
        let largest = dq.amax();
        if largest > cfg.max_step_rad {
            dq *= cfg.max_step_rad / largest;
        }
        let next: Joints = std::array::from_fn(|i| q[i] + dq[i]);
        q = clamp_to_limits(&next);
    }
    best
}

/// The middle of every joint's range.
pub fn mid_range() -> Joints {
    std::array::from_fn(|i| 0.5 * (Q_MIN[i] + Q_MAX[i]))
}

/// Squared joint-space distance between two configurations.
pub fn joint_distance2(a: &Joints, b: &Joints) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// A uniformly random configuration within the joint limits.
pub fn random_configuration(rng: &mut ChaCha8Rng) -> Joints {
    std::array::from_fn(|i| rng.random_range(Q_MIN[i]..=Q_MAX[i]))
}

/// All distinct IK solutions found from `current` and the random seeds, nearest to `current`
/// first. Every solution is within the joint limits and the tolerances of `cfg`.
pub fn solve_all(
    target: &Isometry3<f64>,
    current: &Joints,
    cfg: &IkConfig,
) -> Result<Vec<Joints>, IkError> {
    let finite = target.translation.vector.iter().all(|v| v.is_finite())
        && target.rotation.coords.iter().all(|v| v.is_finite())
        && current.iter().all(|v| v.is_finite());
    if !finite {
        return Err(IkError::NonFinite);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut solutions: Vec<Joints> = Vec::new();
    let mut best_residual = (f64::INFINITY, f64::INFINITY);
    for attempt in 0..=cfg.random_seeds {
        let start = if attempt == 0 {
            *current
        } else {
            random_configuration(&mut rng)
        };
        let (q, ep, eo) = descend(target, &start, current, 0, cfg);
        if ep < best_residual.0 {
            best_residual = (ep, eo);
        }
        if ep <= cfg.position_tolerance_m && eo <= cfg.orientation_tolerance_rad {
            let duplicate = solutions
                .iter()
                .any(|s| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-3));
            if !duplicate {
                solutions.push(q);
            }
        }
    }
    if solutions.is_empty() {
        return Err(IkError::Unreachable {
            best_position_error_m: best_residual.0,
            best_orientation_error_rad: best_residual.1,
        });
    }
    solutions.sort_by(|a, b| joint_distance2(a, current).total_cmp(&joint_distance2(b, current)));
    Ok(solutions)
}

/// The IK solution nearest to `current`.
pub fn solve(target: &Isometry3<f64>, current: &Joints, cfg: &IkConfig) -> Result<Joints, IkError> {
    solve_all(target, current, cfg).map(|s| s[0])
}
