//! Time parametrisation of a joint path: a trapezoidal velocity profile along the path, rest to
//! rest, scaled so that every joint stays within its velocity and acceleration limits.
//!
//! The path parameter `s` grows on segment `k` by `max_j |dq_j| / v_max_j` (the time the segment
//! takes with the slowest joint at full speed), so `ds/dt <= 1` keeps every joint within its
//! velocity limit on every segment. The profile limits `ds/dt` to `velocity_scale` and `d2s/dt2`
//! to `acceleration_scale * min_j a_max_j / v_max_j`.

use super::kinematics::{ACCELERATION_MAX, Joints, VELOCITY_MAX};
use super::rrt::interpolate;

/// A configuration at a time (s from the start of the phase).
pub type TimedJoints = (f64, Joints);

/// Path parameter length of one segment (seconds at full speed of its slowest joint).
fn segment_parameter(a: &Joints, b: &Joints) -> f64 {
    (0..a.len())
        .map(|i| (b[i] - a[i]).abs() / VELOCITY_MAX[i])
        .fold(0.0, f64::max)
}

/// A rest-to-rest trapezoidal profile over a path parameter of length `length`.
struct Trapezoid {
    length: f64,
    speed: f64,
    acceleration: f64,
    accel_time: f64,
    accel_length: f64,
    duration: f64,
}

impl Trapezoid {
    fn new(length: f64, max_speed: f64, acceleration: f64) -> Self {
        let speed = max_speed.min((length * acceleration).sqrt());
        let accel_time = speed / acceleration;
        let accel_length = 0.5 * speed * accel_time;
        let cruise = (length - 2.0 * accel_length).max(0.0) / speed.max(f64::MIN_POSITIVE);
        let duration = if length > 0.0 {
            2.0 * accel_time + cruise
        } else {
            0.0
        };
        Self {
            length,
            speed,
            acceleration,
            accel_time,
            accel_length,
            duration,
        }
    }

    /// The time at which parameter `s` is reached.
    fn time_at(&self, s: f64) -> f64 {
        if self.length <= 0.0 {
            return 0.0;
        }
        let s = s.clamp(0.0, self.length);
        if s <= self.accel_length {
            (2.0 * s / self.acceleration).sqrt()
        } else if s >= self.length - self.accel_length {
            self.duration
                - (2.0 * (self.length - s) / self.acceleration)
                    .max(0.0)
                    .sqrt()
        } else {
            self.accel_time + (s - self.accel_length) / self.speed
        }
    }

    /// The parameter reached at time `t`.
    fn parameter_at(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration);
        if t <= self.accel_time {
            0.5 * self.acceleration * t * t
        } else if t >= self.duration - self.accel_time {
            let r = self.duration - t;
            self.length - 0.5 * self.acceleration * r * r
        } else {
            self.accel_length + (t - self.accel_time) * self.speed
        }
    }
}

/// Times the piecewise-linear joint path `path` rest to rest. The result holds every vertex of the
/// path (so no corner is cut) and samples every `sample_dt_s` between them; times start at 0.
pub fn time_parametrise(
    path: &[Joints],
    velocity_scale: f64,
    acceleration_scale: f64,
    sample_dt_s: f64,
) -> Vec<TimedJoints> {
    let Some(first) = path.first() else {
        return Vec::new();
    };
    let mut cumulative = vec![0.0];
    for w in path.windows(2) {
        let last = *cumulative.last().unwrap_or(&0.0);
        cumulative.push(last + segment_parameter(&w[0], &w[1]));
    }
    let length = *cumulative.last().unwrap_or(&0.0);
    let ratio = (0..VELOCITY_MAX.len())
        .map(|i| ACCELERATION_MAX[i] / VELOCITY_MAX[i])
        .fold(f64::INFINITY, f64::min);
    let profile = Trapezoid::new(
        length,
        velocity_scale.clamp(1e-3, 1.0),
        acceleration_scale.clamp(1e-3, 1.0) * ratio,
    );
    if length <= 0.0 {
        return vec![(0.0, *first)];
    }
    let configuration_at = |s: f64| -> Joints {
        let k = cumulative
            .partition_point(|c| *c <= s)
            .clamp(1, cumulative.len() - 1);
        let (s0, s1) = (cumulative[k - 1], cumulative[k]);
        let f = if s1 > s0 { (s - s0) / (s1 - s0) } else { 1.0 };
        interpolate(&path[k - 1], &path[k], f.clamp(0.0, 1.0))
    };
    let mut timed: Vec<TimedJoints> = path
        .iter()
        .zip(&cumulative)
        .map(|(q, s)| (profile.time_at(*s), *q))
        .collect();
    if sample_dt_s > 0.0 {
        let samples = (profile.duration / sample_dt_s).floor() as usize;
        for k in 1..=samples {
            let t = k as f64 * sample_dt_s;
            if t < profile.duration {
                timed.push((t, configuration_at(profile.parameter_at(t))));
            }
        }
    }
    timed.sort_by(|a, b| a.0.total_cmp(&b.0));
    timed.dedup_by(|b, a| (b.0 - a.0).abs() < 1e-6);
    if let Some(last) = timed.last_mut() {
        last.0 = profile.duration;
    }
    timed
}
