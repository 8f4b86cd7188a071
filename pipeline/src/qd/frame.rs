//! The lift and shake as the motion of the hand's frame, in which the episode is simulated.
//!
//! In the hand's frame the palm stands still and each finger only slides along the closing
//! axis: the driven finger is a body with every other axis locked (a one-axis joint carries
//! the gripper's motor), not a body on a 6-axis joint.
//! The hand's motion reaches the object (and the finger) as the inertial forces of the moving
//! frame, which this module computes exactly from the analytic trajectory: gravity turned into
//! the hand's axes, the frame's acceleration, and the Euler, Coriolis and centrifugal terms.
//! Applied as a force constant over each step with the step's mean acceleration, the object's
//! velocity relative to the hand changes over a step exactly as the trajectory's does, where a
//! kinematic palm moved step by step changes its velocity in one jolt at every step.
//!
//! Coordinates: `H0` is the hand's frame at the start of the shake, `H` the hand's frame at
//! time `t`; the trajectory is translations of the hand's origin (a lift, then one shake along
//! each lab axis) followed by rotations about each hand axis through the TCP, as
//! QD-Grasp-6DoF's shake moves the hand.

use super::episode::PhysicsConfig;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::f64::consts::{PI, TAU};

/// The hand's trajectory during the lift and shake, in the coordinates of its start frame.
#[derive(Clone, Debug, PartialEq)]
pub struct HandMotion {
    /// Direction of the lift (against gravity), in `H0`.
    up: Vector3<f64>,
    /// The lab's x, y and z axes (the translational shake's directions), in `H0`.
    lab_axes: [Vector3<f64>; 3],
    /// Gravity in `H0` (m/s²).
    gravity: Vector3<f64>,
    lift: f64,
    lift_time_s: f64,
    translation: f64,
    translation_period_s: f64,
    rotation: f64,
    rotation_period_s: f64,
}

/// The frame's velocity at one instant: of its origin, in `H0` (m/s), and its angular velocity
/// in `H` (rad/s), with `H`'s orientation in `H0`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FrameVelocity {
    linear_h0: Vector3<f64>,
    angular_h: Vector3<f64>,
    h0_from_h: UnitQuaternion<f64>,
}

/// The loads of one step in the hand's frame `H`, per kilogram: gravity and the terms of the
/// frame's motion, from which [`FrameStep::force`] and [`FrameStep::torque`] follow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameStep {
    /// Gravity in `H` at mid-step (m/s²).
    pub gravity: Vector3<f64>,
    /// The frame origin's mean acceleration over the step, in `H` (m/s²).
    pub acceleration: Vector3<f64>,
    /// The frame's angular velocity at mid-step, in `H` (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// The frame's mean angular acceleration over the step, in `H` (rad/s²).
    pub angular_acceleration: Vector3<f64>,
}

/// `s` -> the shake's displacement profile `2 sin(2πs) sin²(πs)` on `[0, 1]`: one full
/// oscillation, with zero value and slope at both ends.
fn profile(s: f64) -> f64 {
    (TAU * s).sin() - 0.5 * (2.0 * TAU * s).sin()
}

/// The slope of [`profile`].
fn profile_slope(s: f64) -> f64 {
    TAU * ((TAU * s).cos() - (2.0 * TAU * s).cos())
}

impl HandMotion {
    /// The trajectory of `physics`'s lift and shake for a hand whose start orientation in the
    /// lab is `lab_from_h0`.
    pub fn new(physics: &PhysicsConfig, lab_from_h0: &UnitQuaternion<f32>) -> Self {
        let h0_from_lab = lab_from_h0.inverse().cast::<f64>();
        let g_lab = Vector3::from(physics.gravity_m_per_s2).cast::<f64>();
        let up_lab = g_lab.try_normalize(1e-12).map_or(Vector3::z(), |g| -g);
        Self {
            up: h0_from_lab * up_lab,
            lab_axes: [Vector3::x(), Vector3::y(), Vector3::z()].map(|a| h0_from_lab * a),
            gravity: h0_from_lab * g_lab,
            lift: f64::from(physics.lift_m),
            lift_time_s: f64::from(physics.lift_time_s.max(1e-3)),
            translation: f64::from(physics.shake_translation_m),
            translation_period_s: f64::from(physics.shake_translation_period_s),
            rotation: f64::from(physics.shake_rotation_rad),
            rotation_period_s: f64::from(physics.shake_rotation_period_s),
        }
    }

    /// Length of the lift and shake (s); the hand stands still after it.
    pub fn duration_s(&self) -> f64 {
        self.lift_time_s + 3.0 * (self.translation_period_s + self.rotation_period_s)
    }

    /// The frame's velocity `t` seconds after the lift began.
    fn velocity(&self, t: f64) -> FrameVelocity {
        let mut out = FrameVelocity {
            linear_h0: Vector3::zeros(),
            angular_h: Vector3::zeros(),
            h0_from_h: UnitQuaternion::identity(),
        };
        if t < 0.0 {
            return out;
        }
        if t < self.lift_time_s {
            let w = PI / self.lift_time_s;
            out.linear_h0 = self.up * (0.5 * self.lift * w * (w * t).sin());
            return out;
        }
        let mut u = t - self.lift_time_s;
        for axis in &self.lab_axes {
            if u < self.translation_period_s {
                let s = u / self.translation_period_s;
                out.linear_h0 =
                    axis * (self.translation * profile_slope(s) / self.translation_period_s);
                return out;
            }
            u -= self.translation_period_s;
        }
        for axis in [Vector3::x(), Vector3::y(), Vector3::z()] {
            if u < self.rotation_period_s {
                let s = u / self.rotation_period_s;
                out.angular_h = axis * (self.rotation * profile_slope(s) / self.rotation_period_s);
                out.h0_from_h =
                    UnitQuaternion::from_scaled_axis(axis * (self.rotation * profile(s)));
                return out;
            }
            u -= self.rotation_period_s;
        }
        out
    }

    /// The inertial loads of the step from `t0` to `t0 + dt` (s after the lift began).
    pub fn step(&self, t0: f64, dt: f64) -> FrameStep {
        let start = self.velocity(t0);
        let end = self.velocity(t0 + dt);
        let mid = self.velocity(t0 + 0.5 * dt);
        let h_from_h0 = mid.h0_from_h.inverse();
        FrameStep {
            gravity: h_from_h0 * self.gravity,
            acceleration: h_from_h0 * ((end.linear_h0 - start.linear_h0) / dt),
            angular_velocity: mid.angular_h,
            angular_acceleration: (end.angular_h - start.angular_h) / dt,
        }
    }

    /// The loads of a step with the hand at rest in its start pose: gravity alone.
    pub fn at_rest(&self) -> FrameStep {
        FrameStep {
            gravity: self.gravity,
            acceleration: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
        }
    }
}

impl FrameStep {
    /// Gravity and inertial force (N) on a body of `mass_kg` whose centre of mass is at
    /// `com` (m, from the hand's origin) moving at `velocity` (m/s), both in `H`.
    pub fn force(&self, mass_kg: f64, com: &Vector3<f64>, velocity: &Vector3<f64>) -> Vector3<f64> {
        let w = &self.angular_velocity;
        mass_kg
            * (self.gravity
                - self.acceleration
                - self.angular_acceleration.cross(com)
                - 2.0 * w.cross(velocity)
                - w.cross(&w.cross(com)))
    }

    /// Inertial torque (N·m, about the centre of mass, in `H`) on a body of inertia
    /// `inertia` (about its centre of mass, in `H`) turning at `angular_velocity` relative to
    /// the hand, for an integrator that already applies the body's own gyroscopic torque
    /// `-ω_r × I ω_r` (rapier does, implicitly, every substep).
    ///
    /// Euler's equations in the rotating frame, `I ω̇_r = τ - I Ω̇ - ω × I ω + I (ω_r × Ω)`
    /// with `ω = Ω + ω_r`, less the engine's own term: what is left vanishes when the hand
    /// does not turn (`Ω = 0`). Counting `-ω_r × I ω_r` again, once per step, pumped a pinched
    /// object's rocking (several rad/s, alternating every step).
    pub fn torque(&self, inertia: &Matrix3<f64>, angular_velocity: &Vector3<f64>) -> Vector3<f64> {
        let hand = &self.angular_velocity;
        let body = angular_velocity;
        -(inertia * self.angular_acceleration)
            - hand.cross(&(inertia * hand))
            - hand.cross(&(inertia * body))
            - body.cross(&(inertia * hand))
            + inertia * body.cross(hand)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Point3, Translation3};

    /// How far the hand's origin moves in `H0` from `t` to `t + dt`, integrated from
    /// [`HandMotion::velocity`] with fine midpoint steps: an independent path to the
    /// trajectory the loads come from.
    fn advance(motion: &HandMotion, t: f64, dt: f64) -> Vector3<f64> {
        let n = (dt / 1e-5).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        (0..n)
            .map(|i| motion.velocity(t + (i as f64 + 0.5) * h).linear_h0 * h)
            .sum()
    }

    /// The hand's pose in `H0` at time `t`.
    fn integrate_pose(motion: &HandMotion, t: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(advance(motion, 0.0, t)),
            motion.velocity(t).h0_from_h,
        )
    }

    #[test]
    fn the_profile_slope_is_the_derivative_and_the_shake_ends_at_rest() {
        for i in 1..100 {
            let s = f64::from(i) / 100.0;
            let numeric = (profile(s + 1e-6) - profile(s - 1e-6)) / 2e-6;
            assert!((numeric - profile_slope(s)).abs() < 1e-6, "at {s}");
        }
        assert!(profile(1.0).abs() < 1e-12 && profile_slope(1.0).abs() < 1e-12);
        let motion = HandMotion::new(&PhysicsConfig::default(), &UnitQuaternion::identity());
        let end = integrate_pose(&motion, motion.duration_s());
        let lift = f64::from(PhysicsConfig::default().lift_m);
        assert!((end.translation.vector - Vector3::new(0.0, 0.0, lift)).norm() < 1e-6);
        assert!(end.rotation.angle() < 1e-9);
    }

    /// A free body (no contacts, no gravity) in the hand's frame, pushed by the loads of each
    /// step, must stay where it is in the lab, seen from the moving hand.
    #[test]
    fn a_free_body_in_the_hand_frame_stays_put_in_the_lab() {
        let physics = PhysicsConfig {
            gravity_m_per_s2: [0.0; 3],
            ..PhysicsConfig::default()
        };
        let lab_from_h0 = UnitQuaternion::from_euler_angles(0.4_f32, -1.1, 2.0);
        let motion = HandMotion::new(&physics, &lab_from_h0);
        // At rest in the lab, 7 cm off the TCP (where a held object's centre of mass is).
        let x0 = Vector3::new(0.02, -0.03, 0.06);
        let mass = 0.3;
        // The largest distance between the two paths, and the farthest the hand moves the
        // body, integrating at `dt`.
        let run = |dt: f64| {
            let steps = (motion.duration_s() / dt).round() as usize;
            let (mut x, mut v) = (x0, Vector3::zeros());
            let (mut worst, mut farthest): (f64, f64) = (0.0, 0.0);
            let mut hand_position = Vector3::zeros();
            for i in 0..steps {
                let t = i as f64 * dt;
                // Semi-implicit Euler, as rapier integrates a body.
                v += motion.step(t, dt).force(mass, &x, &v) / mass * dt;
                x += v * dt;
                hand_position += advance(&motion, t, dt);
                let h0_from_h = Isometry3::from_parts(
                    Translation3::from(hand_position),
                    motion.velocity(t + dt).h0_from_h,
                );
                let expected = h0_from_h.inverse_transform_point(&Point3::from(x0)).coords;
                worst = worst.max((x - expected).norm());
                farthest = farthest.max((expected - x0).norm());
            }
            (worst, farthest)
        };
        let (worst, farthest) = run(1.0 / 1000.0);
        let (finer, _) = run(1.0 / 4000.0);
        // The hand moves the body by centimetres relative to it (the lift alone by 5 cm); the
        // paths differ by the integration's first-order error alone: under half a millimetre,
        // and shrinking with the step (a missing inertial term would leave centimetres).
        assert!(farthest > 0.04, "{farthest}");
        assert!(worst < 5e-4, "largest difference {worst} m");
        assert!(
            finer < 0.4 * worst,
            "{finer} m at a quarter of the step, {worst} m at it"
        );
    }

    #[test]
    fn gravity_turns_with_the_hand() {
        let physics = PhysicsConfig::default();
        let lab_from_h0 = UnitQuaternion::from_euler_angles(0.4_f32, -1.1, 2.0);
        let motion = HandMotion::new(&physics, &lab_from_h0);
        let g_lab = Vector3::from(physics.gravity_m_per_s2).cast::<f64>();
        let dt = 1.0 / 60.0;
        let mut t = 0.0;
        while t < motion.duration_s() {
            let h0_from_h = integrate_pose(&motion, t + 0.5 * dt).rotation;
            let lab_from_h = lab_from_h0.cast::<f64>() * h0_from_h;
            let expected = lab_from_h.inverse() * g_lab;
            // Equal to the f32 input's precision.
            assert!(
                (motion.step(t, dt).gravity - expected).norm() < 1e-5,
                "at {t} s"
            );
            t += dt;
        }
        assert!(
            (motion.at_rest().gravity - lab_from_h0.inverse().cast::<f64>() * g_lab).norm() < 1e-9
        );
    }

    #[test]
    fn a_body_turning_with_the_hand_feels_only_the_hands_inertia() {
        // A body at rest relative to the spinning hand: no Coriolis term; the torque is the
        // one that turns it with the hand.
        let load = FrameStep {
            gravity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            angular_velocity: Vector3::new(0.0, 0.0, 3.0),
            angular_acceleration: Vector3::new(10.0, 0.0, 0.0),
        };
        let inertia = Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0));
        let torque = load.torque(&inertia, &Vector3::zeros());
        let w = load.angular_velocity;
        let expected = -(inertia * load.angular_acceleration) - w.cross(&(inertia * w));
        assert!((torque - expected).norm() < 1e-12);
        // Centrifugal force at 1 m from the axis: m w² outwards.
        let f = load.force(2.0, &Vector3::new(1.0, 0.0, 0.0), &Vector3::zeros());
        assert!((f - Vector3::new(18.0, 0.0, 0.0)).norm() < 1e-9, "{f}");
    }
}
