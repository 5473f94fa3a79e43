//! `v = (v_r + v_l)/2`, `ω = (v_r − v_l)/(2d)`, integrated exactly along arcs.
//!
//! The paper's Eq. 2 prints `+` in both rows and its Eq. 3 rotates increments that are
//! already rotated; neither is copied here.

use serde::{Deserialize, Serialize};

use crate::frames::{PlanarPose, wrap_angle};
use crate::sensor::WheelState;

/// The geometry of a differential drive.
///
/// The wheel radius multipliers are `diff_drive_controller`'s: the left wheel rolls
/// `wheel_radius_m · left_radius_multiplier` per radian, the right one
/// `wheel_radius_m · right_radius_multiplier`. They are 1 unless a description sets
/// them, and then not written, so a recording of a robot without them reads as before.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DiffDrive {
    /// Wheel radius, metres.
    pub wheel_radius_m: f64,
    /// d: distance from each wheel's contact to the centre of motion, metres (half the
    /// track width).
    pub half_track_m: f64,
    /// The left wheel's radius as a multiple of `wheel_radius_m`.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub left_radius_multiplier: f64,
    /// The right wheel's radius as a multiple of `wheel_radius_m`.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub right_radius_multiplier: f64,
}

fn one() -> f64 {
    1.0
}

fn is_one(value: &f64) -> bool {
    *value == 1.0
}

impl DiffDrive {
    /// Equal wheels of `wheel_radius_m`, `half_track_m` from the centre of motion.
    pub const fn new(wheel_radius_m: f64, half_track_m: f64) -> Self {
        Self {
            wheel_radius_m,
            half_track_m,
            left_radius_multiplier: 1.0,
            right_radius_multiplier: 1.0,
        }
    }

    /// The left wheel's radius, m.
    pub fn left_radius_m(&self) -> f64 {
        self.wheel_radius_m * self.left_radius_multiplier
    }

    /// The right wheel's radius, m.
    pub fn right_radius_m(&self) -> f64 {
        self.wheel_radius_m * self.right_radius_multiplier
    }

    /// The distances `(left, right)` the wheels rolled for angle increments (rad).
    pub fn wheel_distances(&self, left_rad: f64, right_rad: f64) -> (f64, f64) {
        (
            self.left_radius_m() * left_rad,
            self.right_radius_m() * right_rad,
        )
    }

    /// Body velocity `(v, ω)` from the wheels' ground speeds (m/s).
    pub fn body_velocity(&self, left_mps: f64, right_mps: f64) -> (f64, f64) {
        (
            (right_mps + left_mps) / 2.0,
            (right_mps - left_mps) / (2.0 * self.half_track_m),
        )
    }

    /// The wheels' ground speeds `(left, right)` for a body velocity: the inverse of
    /// [`DiffDrive::body_velocity`].
    pub fn wheel_speeds(&self, v_mps: f64, omega_rps: f64) -> (f64, f64) {
        let delta = omega_rps * self.half_track_m;
        (v_mps - delta, v_mps + delta)
    }

    /// Wheel angular rates `(left, right)` in rad/s for a body velocity.
    pub fn wheel_rates(&self, v_mps: f64, omega_rps: f64) -> (f64, f64) {
        let (left, right) = self.wheel_speeds(v_mps, omega_rps);
        (left / self.left_radius_m(), right / self.right_radius_m())
    }
}

/// Moves `pose` along the arc of constant `(v, ω)` for `dt_s` seconds, exactly.
///
/// For ω ≠ 0 the chord of the arc is used: `ΔX = (v/ω)(sin(θ+ωΔt) − sin θ)`,
/// `ΔY = −(v/ω)(cos(θ+ωΔt) − cos θ)`; the straight-line limit is taken near ω = 0
/// through `sinc`-style series so there is no loss of precision.
pub fn integrate_arc(pose: &PlanarPose, v_mps: f64, omega_rps: f64, dt_s: f64) -> PlanarPose {
    let ds = v_mps * dt_s;
    let dtheta = omega_rps * dt_s;
    // Chord length factor sin(x)/x and the heading of the chord: θ + Δθ/2.
    let half = 0.5 * dtheta;
    let sinc = if half.abs() < 1e-6 {
        1.0 - half * half / 6.0
    } else {
        half.sin() / half
    };
    let chord = ds * sinc;
    let heading = pose.yaw_rad + half;
    PlanarPose {
        x_m: pose.x_m + chord * heading.cos(),
        y_m: pose.y_m + chord * heading.sin(),
        yaw_rad: wrap_angle(pose.yaw_rad + dtheta),
        ..*pose
    }
}

/// Dead reckoning from wheel angles: each [`WheelState`] moves the pose by the arc its
/// wheel-angle increments describe. Angles, not rates, are integrated, so no count is
/// lost between samples.
#[derive(Debug, Clone)]
pub struct WheelOdometry {
    drive: DiffDrive,
    pose: PlanarPose,
    last: Option<WheelState>,
}

impl WheelOdometry {
    /// Starts at `pose`; the first wheel state only sets the reference angles.
    pub fn new(drive: DiffDrive, pose: PlanarPose) -> Self {
        Self {
            drive,
            pose,
            last: None,
        }
    }

    /// The current pose.
    pub fn pose(&self) -> PlanarPose {
        self.pose
    }

    /// The stamp of the last wheel state taken, if any.
    pub fn stamp_ns(&self) -> Option<i64> {
        self.last.map(|w| w.stamp_ns)
    }

    /// The arc `(Δs, Δθ)` the wheels describe from `from` to `to`.
    pub fn increment(&self, from: &WheelState, to: &WheelState) -> (f64, f64) {
        let (left, right) = self.drive.wheel_distances(
            to.left_angle_rad - from.left_angle_rad,
            to.right_angle_rad - from.right_angle_rad,
        );
        (
            (left + right) / 2.0,
            (right - left) / (2.0 * self.drive.half_track_m),
        )
    }

    /// Takes one wheel state and returns the new pose.
    pub fn update(&mut self, wheels: &WheelState) -> PlanarPose {
        if let Some(last) = self.last {
            let (ds, dtheta) = self.increment(&last, wheels);
            self.pose = integrate_arc(&self.pose, ds, dtheta, 1.0);
        }
        self.last = Some(*wheels);
        self.pose
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    const DRIVE: DiffDrive = DiffDrive::new(0.035, 0.1);

    fn wheels(stamp_ns: i64, left: f64, right: f64) -> WheelState {
        WheelState {
            stamp_ns,
            left_angle_rad: left,
            right_angle_rad: right,
            left_rate_rps: 0.0,
            right_rate_rps: 0.0,
        }
    }

    #[test]
    fn kinematics_use_the_difference_over_twice_d() {
        let (v, omega) = DRIVE.body_velocity(0.1, 0.3);
        assert!((v - 0.2).abs() < 1e-15);
        assert!((omega - 0.2 / 0.2).abs() < 1e-15);
        let (l, r) = DRIVE.wheel_speeds(v, omega);
        assert!((l - 0.1).abs() < 1e-15 && (r - 0.3).abs() < 1e-15);
    }

    #[test]
    fn straight_line() {
        let start = PlanarPose::new(1.0, 2.0, 0.3);
        let end = integrate_arc(&start, 0.2, 0.0, 10.0);
        assert!((end.x_m - (1.0 + 2.0 * 0.3_f64.cos())).abs() < 1e-12);
        assert!((end.y_m - (2.0 + 2.0 * 0.3_f64.sin())).abs() < 1e-12);
        assert!((end.yaw_rad - 0.3).abs() < 1e-15);

        let mut odo = WheelOdometry::new(DRIVE, PlanarPose::default());
        odo.update(&wheels(0, 0.0, 0.0));
        let angle = 1.0 / DRIVE.wheel_radius_m;
        let pose = odo.update(&wheels(1, angle, angle));
        assert!((pose.x_m - 1.0).abs() < 1e-12 && pose.y_m.abs() < 1e-12);
    }

    #[test]
    fn turn_in_place() {
        let start = PlanarPose::new(0.5, -0.5, 0.0);
        let end = integrate_arc(&start, 0.0, PI / 4.0, 2.0);
        assert_eq!((end.x_m, end.y_m), (0.5, -0.5));
        assert!((end.yaw_rad - PI / 2.0).abs() < 1e-12);

        // Wheels opposite: a quarter turn needs each wheel to roll d·π/2.
        let mut odo = WheelOdometry::new(DRIVE, PlanarPose::default());
        odo.update(&wheels(0, 0.0, 0.0));
        let angle = DRIVE.half_track_m * PI / 2.0 / DRIVE.wheel_radius_m;
        let pose = odo.update(&wheels(1, -angle, angle));
        assert!(pose.x_m.abs() < 1e-15 && pose.y_m.abs() < 1e-15);
        assert!((pose.yaw_rad - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn circle_closes_after_one_period() {
        let (radius, speed) = (0.83, 0.2);
        let period = TAU * radius / speed;
        let omega = speed / radius;
        for steps in [1_usize, 7, 1000, 26_075] {
            let dt = period / steps as f64;
            let mut pose = PlanarPose::new(1.0, -2.0, 0.4);
            for _ in 0..steps {
                pose = integrate_arc(&pose, speed, omega, dt);
            }
            let gap = ((pose.x_m - 1.0).powi(2) + (pose.y_m + 2.0).powi(2)).sqrt();
            assert!(gap < 1e-9, "{steps} steps: gap {gap}");
            assert!(wrap_angle(pose.yaw_rad - 0.4).abs() < 1e-9);
        }
    }

    #[test]
    fn circle_from_wheel_angles_closes() {
        let (radius, speed) = (0.83, 0.2);
        let omega = speed / radius;
        let (left_rate, right_rate) = DRIVE.wheel_rates(speed, omega);
        let period = TAU * radius / speed;
        let steps = 5000;
        let mut odo = WheelOdometry::new(DRIVE, PlanarPose::default());
        for i in 0..=steps {
            let t = period * i as f64 / steps as f64;
            odo.update(&wheels(i, left_rate * t, right_rate * t));
        }
        let pose = odo.pose();
        assert!(pose.x_m.hypot(pose.y_m) < 1e-9, "{pose:?}");
        // Halfway round, the robot is 2r to the left of the start.
        let mut half = WheelOdometry::new(DRIVE, PlanarPose::default());
        half.update(&wheels(0, 0.0, 0.0));
        let t = period / 2.0;
        let pose = half.update(&wheels(1, left_rate * t, right_rate * t));
        assert!(pose.x_m.abs() < 1e-9 && (pose.y_m - 2.0 * radius).abs() < 1e-9);
    }
}
