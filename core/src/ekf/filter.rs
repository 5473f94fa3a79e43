//! The extended Kalman filter over `(X, Y, θ, ω, b, o, k)`; the prediction model is in
//! `motion_model.rs`.

use std::collections::VecDeque;

use nalgebra::UnitQuaternion;

use super::attitude::{AttitudeFilter, AttitudeNoise, base_from_imu};
use super::motion_model::{BIAS, OFFSET, OMEGA, SCALE, THETA, X, Y};
use super::slip::SlipCorrection;
use super::smoother::SmootherLog;
use super::turns::{TurnFigures, TurnObservation, TurnTracker};
use super::{
    ControlJacobian, EkfConfig, EkfStats, FusionMode, STATE_DIM, StateJacobian, StateMatrix,
    StateVector, WheelIncrement, predict_mean, prediction_jacobians,
};
use crate::frames::{PlanarPose, wrap_angle};
use crate::odometry::DiffDrive;
use crate::robot::RobotDescription;
use crate::sensor::{ImuSample, Message, WheelState};
use crate::trajectory::StampedPose;

/// The filter's state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfState {
    /// Time of the state, ns.
    pub stamp_ns: i64,
    /// `(X, Y, θ, ω, b, o, k)`: m, m, rad, rad/s, rad/s, rad, 1 (k: ground distance
    /// per encoder distance).
    pub x: StateVector,
    /// Covariance of `x`.
    pub p: StateMatrix,
}

/// The parts of an IMU message the filter uses: the base's yaw and the body rates,
/// each `None` when not finite, and the orientation and rates as they came (for the
/// attitude).
#[derive(Debug, Clone, Copy)]
struct ImuReading {
    stamp_ns: i64,
    yaw_rad: Option<f64>,
    gyro_rps: Option<[f64; 3]>,
    orientation: UnitQuaternion<f64>,
    raw_gyro_rps: [f64; 3],
}

/// Fuses wheel odometry (prediction) with IMU yaw and gyro rate (updates).
///
/// * **Time.** Messages must come in time order (put them through a
///   [`crate::collate::Collator`]). A reading not newer than its sensor's previous one
///   is rejected; the trajectory starts at the first wheel reading, at
///   [`EkfConfig::start_pose`]. An IMU sample waits for the wheel reading after it; the
///   wheel increment is then split at the sample's stamp (constant wheel speeds within
///   the interval), so each update is applied at its own instant.
/// * **Prediction** (paper Eqs. 5–6 with the exact arc): [`super::predict_mean`], with
///   `P' = F P Fᵀ + G Σᵤ Gᵀ + Q` ([`super::prediction_jacobians`]); each wheel's
///   distance Δ has variance `f²·|Δ|·1 m` ([`EkfConfig`]), and `Q` holds the random walks
///   of b, o and k (k's per metre of mean wheel travel `(|Δl| + |Δr|)/2`).
/// * **Odometry scale** k starts at 1 with [`EkfConfig::odometry_scale_sigma`]. By
///   default yaw and gyro see it through θ and ω at every reading (the wheels'
///   `k·(Δr − Δl)/(2d)` against the IMU). With
///   [`EkfConfig::odometry_scale_from_turns`] whole turns observe it instead: the gyro's heading change integrated over a turn against the
///   encoders' rotation `Σ (Δr − Δl)/(2d)` over the same interval, `h = k·A + b·T`
///   (`turns.rs`, with the errors-in-variables reason why not per reading); the heading
///   and its rate are predicted with k but carry no covariance with it
///   ([`super::StateJacobian::without_turn_scale`]). The cross-covariance
///   `P_{X,k}`, `P_{Y,k}` built up since carries the correction into the position
///   driven with the wrong scale. Counted in [`EkfStats::turns`]; without gyro updates
///   ([`EkfConfig::use_gyro`] off) k keeps its prior.
/// * **Updates** on the *predicted* state (the correction of the paper's Eq. 9, `docs/model.md`):
///   `x = x⁻ + K (z − h(x⁻))`, `K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹`, `P = (I − KH)P⁻(I − KH)ᵀ + KRKᵀ`
///   (Joseph form of Eq. 10). IMU yaw: `h(x) = θ + o`, the innovation wrapped to
///   (−π, π]. The IMU's yaw has an arbitrary zero while the world frame is the start
///   pose, so the offset o is a state: the first yaw reading ψ₀ initialises it to
///   `ψ₀ − θ̂(t₀)` with variance `P_θθ + R` (correlated with θ), and later readings
///   refine it (while the heading is still known from the start, e.g. at rest). With
///   [`EkfConfig::estimate_yaw_offset`] off, o stays fixed at that first value. Gyro:
///   `h(x) = ω + b`, the body rates (p, q, r) turned into the heading's rate
///   `ψ̇ = (q sin φ + r cos φ)/cos ϑ` with the attitude (φ, ϑ) (on a level floor: r).
/// * **Attitude** ([`EkfConfig::imu_attitude`]): roll φ and pitch ϑ from the IMU's
///   orientation through [`AttitudeFilter`] (gyro-carried, gated), applied at each
///   sample's stamp. Each wheel increment then climbs along the floor, the attitude
///   less the chassis' resting one ([`EkfConfig::resting_roll_pitch_rad`]): of the
///   ground distance
///   `Δs = k·(Δl + Δr)/2` the horizontal part `Δs cos ϑ` moves (X, Y), `−Δs sin ϑ`
///   moves Z, and the wheels' turn about the body's z becomes the heading's
///   `Δθ / (cos φ cos ϑ)` (`r = ψ̇ cos ϑ cos φ` at a steady attitude). Z is carried beside the state (no update observes it).
/// * **Gating.** An innovation ν with `ν²/S` above the sensor's χ² threshold is
///   rejected and counted; so is a NaN or infinite component (only that component).
///
/// [`FusionMode::Odometry`] runs the prediction only, with k held at exactly 1: its
/// poses equal [`crate::odometry::WheelOdometry`]'s bit for bit.
#[derive(Debug, Clone)]
pub struct Ekf {
    config: EkfConfig,
    drive: DiffDrive,
    state: Option<EkfState>,
    last_wheels: Option<WheelState>,
    last_imu_stamp_ns: Option<i64>,
    pending_imu: VecDeque<ImuReading>,
    yaw_offset_initialised: bool,
    base_from_imu: UnitQuaternion<f64>,
    attitude: AttitudeFilter,
    /// Height of the base, m (carried beside the state).
    z_m: f64,
    /// Roll and pitch of the poses when there is no attitude: the start pose's.
    start_roll_pitch_rad: (f64, f64),
    output: VecDeque<StampedPose>,
    stats: EkfStats,
    smoother: Option<SmootherLog>,
    turns: TurnTracker,
    slip: Option<SlipCorrection>,
}

impl Ekf {
    /// A filter for `robot` (its drive geometry) with `config` (its noise figures,
    /// usually [`EkfConfig::from_robot`]).
    pub fn new(robot: &RobotDescription, config: EkfConfig) -> Self {
        let base_from_imu = base_from_imu(&robot.imu);
        let noise = AttitudeNoise {
            reading_sigma_rad: config.roll_pitch_sigma_rad,
            gyro_sigma_rps: config.gyro_sigma_rps,
            angle_walk_rad_per_sqrt_s: config.attitude_walk_rad_per_sqrt_s,
            bias_sigma_rps: config.gyro_bias_sigma_rps,
            bias_walk_rps_per_sqrt_s: config.gyro_bias_walk_rps_per_sqrt_s,
            gate_chi2: config.attitude_gate_chi2,
        };
        // A count's distance on each wheel; the rotation over an interval has the
        // truncation error of its two ends, each uniform over a count: q²/6 per wheel.
        let counts_per_rev = f64::from(robot.encoder.counts_per_rev.max(1));
        let count_m = |radius_m: f64| std::f64::consts::TAU * radius_m / counts_per_rev;
        let track_m = 2.0 * robot.drive.half_track_m;
        let quantisation_variance = (count_m(robot.drive.left_radius_m()).powi(2)
            + count_m(robot.drive.right_radius_m()).powi(2))
            / 6.0
            / track_m.powi(2);
        let turns = TurnTracker::new(TurnFigures {
            rate_rps: config.turn_rate_rps,
            min_rad: config.turn_min_rad,
            gyro_sigma_rps: config.gyro_sigma_rps,
            quantisation_variance,
        });
        Self {
            config,
            drive: robot.drive,
            state: None,
            last_wheels: None,
            last_imu_stamp_ns: None,
            pending_imu: VecDeque::new(),
            yaw_offset_initialised: false,
            base_from_imu,
            attitude: AttitudeFilter::new(noise, base_from_imu),
            z_m: 0.0,
            start_roll_pitch_rad: (0.0, 0.0),
            output: VecDeque::new(),
            stats: EkfStats::default(),
            smoother: None,
            turns,
            slip: config.slip_correction.map(SlipCorrection::new),
        }
    }

    /// Records what a Rauch–Tung–Striebel pass needs from here on (memory grows with
    /// the drive: ≈ 0.95 kB per prediction), for [`Ekf::take_smoothed_poses`].
    pub fn record_for_smoothing(&mut self) {
        self.smoother.get_or_insert_with(SmootherLog::default);
    }

    /// Every pose emitted since [`Ekf::record_for_smoothing`], smoothed with all the
    /// readings so far (same stamps and roll/pitch, revised (X, Y, θ) and covariance);
    /// empty when not recording. Recording stops and its memory is freed.
    pub fn take_smoothed_poses(&mut self) -> Vec<StampedPose> {
        match (self.smoother.take(), &self.state) {
            (Some(log), Some(state)) => log.smooth((&state.x, &state.p)),
            _ => Vec::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &EkfConfig {
        &self.config
    }

    /// The current state (`None` before the first wheel reading).
    pub fn state(&self) -> Option<&EkfState> {
        self.state.as_ref()
    }

    /// What the filter did with each sensor's readings.
    pub fn stats(&self) -> &EkfStats {
        &self.stats
    }

    /// IMU samples waiting for the next wheel reading.
    pub fn waiting_imu(&self) -> usize {
        self.pending_imu.len()
    }

    /// Takes one message: wheels and IMU are used, scans and truth ignored.
    pub fn push(&mut self, message: &Message) {
        match message {
            Message::Wheels(wheels) => self.push_wheels(wheels),
            Message::Imu(imu) => self.push_imu(imu),
            Message::Scan(_) | Message::TruthPose(_) | Message::TruthHits(_) => {}
        }
    }

    /// The poses estimated since the last call, oldest first.
    pub fn poses(&mut self) -> impl Iterator<Item = StampedPose> + '_ {
        self.output.drain(..)
    }

    /// Ends the stream: IMU samples after the last wheel reading cannot be placed and
    /// are counted as stale.
    pub fn finish(&mut self) {
        self.stats.imu.stale += self.pending_imu.len() as u64;
        self.pending_imu.clear();
    }

    /// Takes one wheel reading: predicts through it, applying the waiting IMU samples
    /// at their stamps on the way.
    pub fn push_wheels(&mut self, wheels: &WheelState) {
        if !(wheels.left_angle_rad.is_finite() && wheels.right_angle_rad.is_finite()) {
            self.stats.wheels.non_finite += 1;
            return;
        }
        let Some(last) = self.last_wheels else {
            self.start(wheels);
            return;
        };
        if wheels.stamp_ns <= last.stamp_ns {
            self.stats.wheels.backwards += 1;
            return;
        }
        self.stats.wheels.accepted += 1;
        self.last_wheels = Some(*wheels);
        let span_ns = (wheels.stamp_ns - last.stamp_ns) as f64;
        let (left_m, right_m) = self.drive.wheel_distances(
            wheels.left_angle_rad - last.left_angle_rad,
            wheels.right_angle_rad - last.right_angle_rad,
        );
        let increment = self.without_slip(&WheelIncrement {
            left_m,
            right_m,
            dt_s: span_ns * 1e-9,
        });
        let mut consumed = 0.0;
        while let Some(reading) = self
            .pending_imu
            .front()
            .filter(|r| r.stamp_ns <= wheels.stamp_ns)
            .copied()
        {
            self.pending_imu.pop_front();
            let reached = (reading.stamp_ns - last.stamp_ns) as f64 / span_ns;
            if reached > consumed {
                self.predict(&increment.scaled(reached - consumed), reading.stamp_ns);
                consumed = reached;
            }
            self.update_imu(&reading);
            self.emit();
        }
        if consumed == 0.0 {
            self.predict(&increment, wheels.stamp_ns);
            self.emit();
        } else if consumed < 1.0 {
            self.predict(&increment.scaled(1.0 - consumed), wheels.stamp_ns);
            self.emit();
        }
    }

    /// `increment` (ending at the wheel reading being taken) with a slip burst taken
    /// off the wheel that over-read: the gyro's turn over the interval is the mean
    /// rate of the IMU samples waiting inside it, less the bias estimate. Unchanged
    /// without the correction, the gyro, or a sample inside the interval.
    fn without_slip(&mut self, increment: &WheelIncrement) -> WheelIncrement {
        let (Some(slip), Some(state), Some(end)) =
            (self.slip.as_mut(), self.state.as_ref(), self.last_wheels)
        else {
            return *increment;
        };
        if !self.config.use_gyro || self.config.mode != FusionMode::Ekf {
            return *increment;
        }
        let (sum, count) = self
            .pending_imu
            .iter()
            .take_while(|r| r.stamp_ns <= end.stamp_ns)
            .filter_map(|r| r.gyro_rps.map(|g| g[2]))
            .fold((0.0, 0_u32), |(sum, count), rate| (sum + rate, count + 1));
        if count == 0 {
            return *increment;
        }
        let turn_rad = (sum / f64::from(count) - state.x[BIAS]) * increment.dt_s;
        let corrected = slip.correct(
            increment,
            turn_rad,
            state.p[(BIAS, BIAS)].max(0.0).sqrt(),
            2.0 * self.drive.half_track_m,
            state.x[SCALE],
        );
        self.stats.slip = slip.stats();
        corrected
    }

    /// Takes one IMU sample; it waits for the wheel reading after it (or is applied at
    /// once when it falls on the filter's current stamp).
    pub fn push_imu(&mut self, imu: &ImuSample) {
        if self.config.mode == FusionMode::Odometry {
            self.stats.imu.ignored += 1;
            return;
        }
        if self
            .last_imu_stamp_ns
            .is_some_and(|last| imu.stamp_ns <= last)
        {
            self.stats.imu.backwards += 1;
            return;
        }
        let Some(state_stamp_ns) = self.state.map(|s| s.stamp_ns) else {
            // Before the trajectory starts.
            self.stats.imu.stale += 1;
            return;
        };
        if imu.stamp_ns < state_stamp_ns {
            self.stats.imu.stale += 1;
            return;
        }
        self.last_imu_stamp_ns = Some(imu.stamp_ns);
        self.stats.imu.accepted += 1;
        let q = imu.orientation.quaternion();
        let orientation_finite = q.coords.iter().all(|c| c.is_finite());
        // The base's yaw: the orientation through the IMU's mount.
        let (_, _, yaw) = (imu.orientation * self.base_from_imu.inverse()).euler_angles();
        let raw_gyro_rps: [f64; 3] = imu.angular_velocity_rps.into();
        let gyro = self.base_from_imu * imu.angular_velocity_rps;
        let reading = ImuReading {
            stamp_ns: imu.stamp_ns,
            yaw_rad: (orientation_finite && yaw.is_finite()).then_some(yaw),
            gyro_rps: gyro.iter().all(|g| g.is_finite()).then(|| gyro.into()),
            orientation: imu.orientation,
            raw_gyro_rps,
        };
        if imu.stamp_ns == state_stamp_ns {
            self.update_imu(&reading);
            self.emit();
            return;
        }
        let oldest_kept_ns = imu.stamp_ns.saturating_sub(self.config.max_imu_wait_ns);
        while self
            .pending_imu
            .front()
            .is_some_and(|r| r.stamp_ns < oldest_kept_ns)
        {
            self.pending_imu.pop_front();
            self.stats.imu.stale += 1;
        }
        self.pending_imu.push_back(reading);
    }

    fn start(&mut self, wheels: &WheelState) {
        self.stats.wheels.accepted += 1;
        self.last_wheels = Some(*wheels);
        let start = self.config.start_pose;
        let mut p = StateMatrix::zeros();
        p[(OMEGA, OMEGA)] = 1.0;
        if self.config.estimate_gyro_bias {
            p[(BIAS, BIAS)] = self.config.gyro_bias_sigma_rps.powi(2);
        }
        if self.estimates_scale() {
            p[(SCALE, SCALE)] = self.config.odometry_scale_sigma.powi(2);
        }
        // The yaw offset's variance is set by the first yaw reading.
        self.z_m = start.z_m;
        self.start_roll_pitch_rad = (start.roll_rad, start.pitch_rad);
        self.state = Some(EkfState {
            stamp_ns: wheels.stamp_ns,
            x: StateVector::from_column_slice(&[
                start.x_m,
                start.y_m,
                start.yaw_rad,
                0.0,
                0.0,
                0.0,
                1.0,
            ]),
            p,
        });
        self.emit();
    }

    /// Whether k is a state (otherwise it stays at exactly 1 with zero variance).
    fn estimates_scale(&self) -> bool {
        self.config.estimate_odometry_scale && self.config.mode == FusionMode::Ekf
    }

    /// The attitude the poses and the prediction use: `None` while planar.
    fn attitude(&self) -> Option<(f64, f64)> {
        if self.config.imu_attitude && self.config.mode == FusionMode::Ekf {
            self.attitude.roll_pitch_rad()
        } else {
            None
        }
    }

    fn predict(&mut self, increment: &WheelIncrement, stamp_ns: i64) {
        let estimates_scale = self.estimates_scale();
        let attitude = self.attitude();
        let Some(state) = self.state.as_mut() else {
            return;
        };
        // On a tilted base: the horizontal part of the distance and of the turn, the
        // height gained.
        let tilted;
        let [rest_roll, rest_pitch] = self.config.resting_roll_pitch_rad;
        let increment = match attitude.map(|(roll, pitch)| (roll - rest_roll, pitch - rest_pitch)) {
            Some((roll, pitch)) => {
                let (sin_pitch, cos_pitch) = pitch.sin_cos();
                let (ds_encoder, _) = increment.arc(self.drive.half_track_m);
                self.z_m -= state.x[SCALE] * ds_encoder * sin_pitch;
                tilted = increment.tilted(cos_pitch, 1.0 / (roll.cos() * cos_pitch));
                &tilted
            }
            None => increment,
        };
        let (f, g) = prediction_jacobians(&state.x, increment, self.drive.half_track_m);
        let from_turns = estimates_scale && self.config.odometry_scale_from_turns;
        let f = if from_turns {
            f.without_turn_scale()
        } else {
            f
        };
        let variance =
            |distance_m: f64| self.config.distance_sigma_fraction.powi(2) * distance_m.abs();
        let sigma_u = [variance(increment.left_m), variance(increment.right_m)];
        if from_turns {
            // The heading's turn per unit k, and its variance from the wheels' noise.
            let (_, turn_rad) = increment.arc(self.drive.half_track_m);
            let track_m = 2.0 * self.drive.half_track_m;
            self.turns
                .add_encoders(turn_rad, (sigma_u[0] + sigma_u[1]) / track_m.powi(2));
        }
        // Q's random walks, on the diagonal.
        let mut walks = [0.0; STATE_DIM];
        if self.config.estimate_gyro_bias {
            walks[BIAS] = self.config.gyro_bias_walk_rps_per_sqrt_s.powi(2) * increment.dt_s;
        }
        if self.config.estimate_yaw_offset && self.yaw_offset_initialised {
            walks[OFFSET] = self.config.yaw_offset_walk_rad_per_sqrt_s.powi(2) * increment.dt_s;
        }
        if estimates_scale {
            let travel_m = 0.5 * (increment.left_m.abs() + increment.right_m.abs());
            walks[SCALE] = self.config.odometry_scale_walk_per_sqrt_m.powi(2) * travel_m;
        }
        let filtered = self.smoother.is_some().then_some((state.x, state.p));
        state.x = predict_mean(&state.x, increment, self.drive.half_track_m);
        propagate_covariance(&mut state.p, &f, &g, sigma_u, walks);
        state.stamp_ns = stamp_ns;
        if let (Some(log), Some((filtered_x, filtered_p))) = (self.smoother.as_mut(), filtered) {
            log.record_prediction(
                (&filtered_x, &filtered_p),
                &f.to_matrix(),
                (&state.x, &state.p),
            );
        }
    }

    fn update_imu(&mut self, reading: &ImuReading) {
        if self.config.imu_attitude {
            self.attitude
                .push(reading.stamp_ns, &reading.orientation, reading.raw_gyro_rps);
            self.stats.attitude = self.attitude.counts();
            self.stats.attitude_resets = self.attitude.resets();
        }
        match reading.yaw_rad {
            None => self.stats.yaw.non_finite += 1,
            Some(_) if !self.config.use_yaw => self.stats.yaw.ignored += 1,
            Some(yaw) => self.update_yaw(yaw),
        }
        // The heading's rate from the body rates, through the attitude.
        let heading_rate = reading.gyro_rps.map(|[_, q, r]| match self.attitude() {
            Some((roll, pitch)) => {
                let (sin_roll, cos_roll) = roll.sin_cos();
                (q * sin_roll + r * cos_roll) / pitch.cos()
            }
            None => r,
        });
        // A turn integrates every finite rate, gated or not: the gate guards the rate
        // update against ω's prediction (at a turn's edge the wheels may have stopped
        // while the gyro still reads the turn), and the turn's own gate catches a rate
        // that the encoders did not see.
        let used_rate = match heading_rate {
            None => {
                self.stats.gyro.non_finite += 1;
                None
            }
            Some(_) if !self.config.use_gyro => {
                self.stats.gyro.ignored += 1;
                None
            }
            Some(rate) => {
                self.update_gyro(rate);
                Some(rate)
            }
        };
        if self.estimates_scale() && self.config.odometry_scale_from_turns {
            let bias = self.state.map_or(0.0, |s| s.x[BIAS]);
            match used_rate {
                Some(rate) => {
                    if let Some(turn) = self.turns.sample(reading.stamp_ns, rate - bias) {
                        self.update_turn(&turn);
                    }
                }
                None => self.turns.gap(),
            }
        }
    }

    /// A whole turn's observation of k (and of the gyro bias over its duration).
    fn update_turn(&mut self, turn: &TurnObservation) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        let k = state.x[SCALE];
        // The bias' walk about its value at the turn's end, integrated over the turn.
        let walk =
            self.config.gyro_bias_walk_rps_per_sqrt_s.powi(2) * turn.duration_s.powi(3) / 3.0;
        let variance = turn.gyro_variance + walk + k * k * turn.encoder_variance;
        // The turn's rates were taken less the bias: what is left is its error over T.
        let innovation = turn.gyro_rad - k * turn.encoder_rad;
        let h = [(SCALE, turn.encoder_rad), (BIAS, turn.duration_s)];
        if scalar_update(state, &h, innovation, variance, self.config.turn_gate_chi2) {
            self.stats.turns.accepted += 1;
        } else {
            self.stats.turns.gated += 1;
        }
    }

    fn update_yaw(&mut self, imu_yaw_rad: f64) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        let variance = self.config.yaw_sigma_rad.powi(2);
        if !self.yaw_offset_initialised {
            // The first reading fixes the IMU's zero: o = ψ₀ − θ − n.
            let offset = wrap_angle(imu_yaw_rad - state.x[THETA]);
            self.yaw_offset_initialised = true;
            state.x[OFFSET] = offset;
            if self.config.estimate_yaw_offset {
                for j in 0..STATE_DIM {
                    let c = -state.p[(THETA, j)];
                    state.p[(OFFSET, j)] = c;
                    state.p[(j, OFFSET)] = c;
                }
                state.p[(OFFSET, OFFSET)] = state.p[(THETA, THETA)] + variance;
            }
            self.stats.yaw.accepted += 1;
            return;
        }
        let innovation = wrap_angle(imu_yaw_rad - (state.x[THETA] + state.x[OFFSET]));
        let h = [(THETA, 1.0), (OFFSET, 1.0)];
        if scalar_update(state, &h, innovation, variance, self.config.yaw_gate_chi2) {
            state.x[OFFSET] = wrap_angle(state.x[OFFSET]);
            self.stats.yaw.accepted += 1;
        } else {
            self.stats.yaw.gated += 1;
        }
    }

    fn update_gyro(&mut self, rate_rps: f64) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        let innovation = rate_rps - (state.x[OMEGA] + state.x[BIAS]);
        let h = [(OMEGA, 1.0), (BIAS, 1.0)];
        let variance = self.config.gyro_sigma_rps.powi(2);
        if scalar_update(state, &h, innovation, variance, self.config.gyro_gate_chi2) {
            self.stats.gyro.accepted += 1;
        } else {
            self.stats.gyro.gated += 1;
        }
    }

    fn emit(&mut self) {
        let Some(state) = self.state else {
            return;
        };
        let (roll_rad, pitch_rad) = self.attitude().unwrap_or(self.start_roll_pitch_rad);
        self.stats.poses += 1;
        let pose = StampedPose {
            stamp_ns: state.stamp_ns,
            pose: PlanarPose {
                x_m: state.x[X],
                y_m: state.x[Y],
                yaw_rad: state.x[THETA],
                z_m: self.z_m,
                roll_rad,
                pitch_rad,
            },
            covariance: state.p.fixed_view::<3, 3>(0, 0).into_owned(),
        };
        if let Some(log) = self.smoother.as_mut() {
            log.record_emitted(pose);
        }
        self.output.push_back(pose);
    }
}

// Why sparse: F is the identity but for a few entries, G has four non-zero rows and a
// measurement row h one or two non-zeros, so the dense 7×7 products of
// `F P Fᵀ + G Σᵤ Gᵀ + Q` and of the Joseph form spent most of their time multiplying
// zeros. The functions below compute the same expressions over the non-zeros only,
// each result's lower triangle mirrored into the upper, so P stays exactly symmetric.

/// `P ← F P Fᵀ + G diag(σᵤ²) Gᵀ + diag(walks)` (P symmetric), over F's diagonal and
/// the few off-diagonal entries the motion model gives ([`StateJacobian`]).
fn propagate_covariance(
    p: &mut StateMatrix,
    f: &StateJacobian,
    g: &ControlJacobian,
    sigma_u: [f64; 2],
    walks: [f64; STATE_DIM],
) {
    let diagonal = f.diagonal();
    // P Fᵀ: column i is F_ii P[:, i] + Σ_{j≠i} F_ij P[:, j].
    let mut pft = *p;
    for (i, &fii) in diagonal.iter().enumerate() {
        for r in 0..STATE_DIM {
            pft[(r, i)] *= fii;
        }
    }
    for ((i, j), fij) in f.off_diagonal_entries() {
        for r in 0..STATE_DIM {
            pft[(r, i)] += fij * p[(r, j)];
        }
    }
    // Lower triangle of G Σᵤ Gᵀ + F (P Fᵀ): (F P Fᵀ)_rc = F_rr (P Fᵀ)_rc +
    // Σ_{j≠r} F_rj (P Fᵀ)_jc. P itself is no longer read.
    for (r, &frr) in diagonal.iter().enumerate() {
        for c in 0..=r {
            let noise = sigma_u[0] * g[(r, 0)] * g[(c, 0)] + sigma_u[1] * g[(r, 1)] * g[(c, 1)];
            p[(r, c)] = noise + frr * pft[(r, c)];
        }
    }
    for ((r, j), frj) in f.off_diagonal_entries() {
        for c in 0..=r {
            p[(r, c)] += frj * pft[(j, c)];
        }
    }
    for r in 0..STATE_DIM {
        for c in 0..r {
            p[(c, r)] = p[(r, c)];
        }
        p[(r, r)] += walks[r];
    }
}

/// One scalar measurement update on the predicted state, with the measurement row `h`
/// given by its non-zeros `(index, coefficient)`; returns `false` (and leaves the state
/// alone) when the innovation fails the Mahalanobis gate `ν²/S ≤ gate`.
fn scalar_update(
    state: &mut EkfState,
    h: &[(usize, f64)],
    innovation: f64,
    variance: f64,
    gate_chi2: f64,
) -> bool {
    // u = P hᵀ, a sum of columns of P; h P hᵀ = h u.
    let mut u = StateVector::zeros();
    for &(j, hj) in h {
        u += hj * state.p.column(j);
    }
    let hph: f64 = h.iter().map(|&(j, hj)| hj * u[j]).sum();
    let s = hph + variance;
    if !s.is_finite() || s <= 0.0 || innovation * innovation / s > gate_chi2 {
        return false;
    }
    let k = u / s;
    state.x += k * innovation;
    state.x[THETA] = wrap_angle(state.x[THETA]);
    // Joseph form with the rank-one K H: M = (I − k h) P = P − k uᵀ (h P = uᵀ, P
    // symmetric), M (I − k h)ᵀ = M − z kᵀ with z = M hᵀ = u − k·(h P hᵀ); plus k R kᵀ.
    // In place: each entry of the lower triangle is read once, before it (and its
    // mirror) is written.
    let z = u - k * hph;
    let p = &mut state.p;
    for r in 0..STATE_DIM {
        for c in 0..=r {
            let v = p[(r, c)] - k[r] * u[c] - z[r] * k[c] + variance * k[r] * k[c];
            p[(r, c)] = v;
            p[(c, r)] = v;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The sparse prediction of P equals the dense `F P Fᵀ + G Σᵤ Gᵀ + Q`, with F and G
    /// of the motion model at random states and increments (and no interval, where F
    /// keeps ω).
    #[test]
    fn covariance_prediction_equals_the_dense_products() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for case in 0..500 {
            let mut x = StateVector::from_fn(|_, _| rng.random_range(-3.0..3.0));
            x[SCALE] = rng.random_range(0.9..1.1);
            let increment = WheelIncrement {
                left_m: rng.random_range(-0.1..0.1),
                right_m: rng.random_range(-0.1..0.1),
                dt_s: if case % 10 == 0 {
                    0.0
                } else {
                    rng.random_range(0.001..0.2)
                },
            };
            let (f, g) = prediction_jacobians(&x, &increment, 0.2);
            let a = StateMatrix::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let p = a * a.transpose();
            let sigma_u = [rng.random_range(0.0..1e-4), rng.random_range(0.0..1e-4)];
            let walks = std::array::from_fn(|_| rng.random_range(0.0..1e-6));

            let mut sparse = p;
            propagate_covariance(&mut sparse, &f, &g, sigma_u, walks);
            let dense_f = f.to_matrix();
            let sigma = nalgebra::Matrix2::from_diagonal(&sigma_u.into());
            let dense = dense_f * p * dense_f.transpose()
                + g * sigma * g.transpose()
                + StateMatrix::from_diagonal(&walks.into());

            assert_eq!(sparse, sparse.transpose(), "case {case}: not symmetric");
            let error = (sparse - dense).abs().max();
            assert!(
                error <= 1e-12 * dense.abs().max(),
                "case {case}: {error:e}\n{sparse}\n{dense}"
            );
        }
    }
}
