//! What a simulation run injects and how the sensors err.
//!
//! The nominal noise figures (σ of lidar range, IMU angles and rates, encoder distance)
//! come from [`SimConfig::robot`], the same [`RobotDescription`] the recording carries,
//! so the estimator is told what the simulator does. The structs here add the switches
//! and the figures the description has no field for (biases, dropout, random walks).

use scantwin_core::frames::MountAngles;
use scantwin_core::robot::RobotDescription;
use scantwin_scenes::robot::TrueRobot;

use crate::SimError;

/// Everything a simulation run needs besides the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Seed of every random draw.
    pub seed: u64,
    /// The true (injected) lidar mount angles; the recording keeps the nominal ones.
    pub mount_error: MountAngles,
    /// Longitudinal wheel slip `s`: the encoder turns `(1 + s)` times what the ground
    /// advance needs, so encoder distance = `(1 + s)` × true distance (see `slip.rs`).
    pub slip_fraction: f64,
    /// Simulated time, s; `None`: until the plan is done (plus [`Self::tail_s`]).
    pub duration_s: Option<f64>,
    /// Time simulated after the plan is done, s (`duration_s = None` only).
    pub tail_s: f64,
    /// Physics steps per second (≥ 240: slower rates make the wheels hop).
    pub physics_rate_hz: f64,
    /// Solver iterations per step (≥ 4).
    pub solver_iterations: usize,
    /// The robot's nominal geometry and sensor figures (what the recording carries).
    pub robot: RobotDescription,
    /// The physical robot: its true wheel radii and separation and its chassis
    /// (`robot.toml`'s `[truth]` and `[chassis]`); `None`: exactly the nominal robot
    /// on the reference chassis. Its `mount` is not read here: the true mount is
    /// [`Self::mount_error`].
    pub body: Option<TrueRobot>,
    /// Lidar errors.
    pub lidar: LidarNoise,
    /// IMU errors.
    pub imu: ImuNoise,
    /// Encoder errors.
    pub encoder: EncoderNoise,
    /// Random slip bursts.
    pub slip_events: SlipEvents,
    /// The plan follower.
    pub controller: ControllerConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            mount_error: MountAngles::default(),
            slip_fraction: 0.0,
            duration_s: None,
            tail_s: 0.5,
            physics_rate_hz: 240.0,
            solver_iterations: 4,
            robot: RobotDescription::default(),
            body: None,
            lidar: LidarNoise::default(),
            imu: ImuNoise::default(),
            encoder: EncoderNoise::default(),
            slip_events: SlipEvents::default(),
            controller: ControllerConfig::default(),
        }
    }
}

/// The σ an exact (noise-off) IMU declares: small, but not zero, so a filter's
/// covariances stay invertible.
const EXACT_IMU_SIGMA: f64 = 1e-6;

impl SimConfig {
    /// The same configuration with every random error switched off: exact lidar ranges
    /// (still quantised), no dropout, exact IMU, encoders without scale error (still
    /// quantised), no slip bursts. Injected mount error and slip fraction stay.
    ///
    /// The robot description then states the IMU's figures as what they are, exact to
    /// a micro-radian, so an estimator that reads them trusts the IMU accordingly.
    pub fn without_noise(mut self) -> Self {
        self.lidar.enabled = false;
        self.lidar.dropout = false;
        self.imu.enabled = false;
        self.robot.imu.roll_pitch_sigma_rad = EXACT_IMU_SIGMA;
        self.robot.imu.yaw_sigma_rad = EXACT_IMU_SIGMA;
        self.robot.imu.gyro_sigma_rps = EXACT_IMU_SIGMA;
        self.encoder.enabled = false;
        self.slip_events.enabled = false;
        self
    }

    /// The physical robot: [`Self::body`], else the nominal one.
    pub fn true_robot(&self) -> TrueRobot {
        self.body.unwrap_or_else(|| TrueRobot::nominal(&self.robot))
    }

    /// Checks every field; the error names the field.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |key: &'static str, message: &str| {
            Err(SimError::InvalidConfig {
                key,
                message: message.to_owned(),
            })
        };
        if !(self.physics_rate_hz.is_finite() && self.physics_rate_hz >= 240.0) {
            return bad("physics_rate_hz", "expected ≥ 240 Hz");
        }
        if self.physics_rate_hz > 100_000.0 {
            return bad("physics_rate_hz", "expected ≤ 100 kHz");
        }
        if self.solver_iterations < 4 {
            return bad("solver_iterations", "expected ≥ 4");
        }
        if !(self.slip_fraction.is_finite() && (0.0..1.0).contains(&self.slip_fraction)) {
            return bad("slip_fraction", "expected 0 ≤ s < 1");
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return bad("duration_s", "expected > 0 s");
        }
        if !(self.tail_s.is_finite() && self.tail_s >= 0.0) {
            return bad("tail_s", "expected ≥ 0 s");
        }
        let m = self.mount_error.to_array();
        if m.iter().any(|a| !a.is_finite() || a.abs() > 0.5) {
            return bad("mount_error", "expected finite angles within ±0.5 rad");
        }
        let lidar = &self.robot.lidar;
        if !(lidar.sample_rate_hz >= 100.0 && lidar.sample_rate_hz <= 100_000.0) {
            return bad("robot.lidar.sample_rate_hz", "expected 100 Hz – 100 kHz");
        }
        if !(lidar.scan_rate_hz > 0.5 && lidar.scan_rate_hz * 10.0 <= lidar.sample_rate_hz) {
            return bad(
                "robot.lidar.scan_rate_hz",
                "expected > 0.5 Hz and ≥ 10 beams per revolution",
            );
        }
        if !(lidar.range_min_m >= 0.0 && lidar.range_max_m > lidar.range_min_m) {
            return bad(
                "robot.lidar.range_max_m",
                "expected range_max_m > range_min_m ≥ 0",
            );
        }
        if !(lidar.range_step_m >= 0.0 && lidar.range_sigma_fraction >= 0.0) {
            return bad("robot.lidar.range_step_m", "expected ≥ 0");
        }
        if !(self.robot.imu.rate_hz > 0.0 && self.robot.imu.rate_hz <= self.physics_rate_hz) {
            return bad("robot.imu.rate_hz", "expected 0 < rate ≤ physics_rate_hz");
        }
        let enc = &self.robot.encoder;
        if !(enc.rate_hz >= 10.0 && enc.rate_hz <= self.physics_rate_hz) {
            return bad(
                "robot.encoder.rate_hz",
                "expected 10 Hz ≤ rate ≤ physics_rate_hz",
            );
        }
        if enc.counts_per_rev == 0 {
            return bad("robot.encoder.counts_per_rev", "expected > 0");
        }
        let drive = &self.robot.drive;
        if !(drive.wheel_radius_m > 0.005 && drive.wheel_radius_m < 0.5) {
            return bad("robot.drive.wheel_radius_m", "expected 5 mm – 0.5 m");
        }
        if !(drive.half_track_m > drive.wheel_radius_m * 0.5 && drive.half_track_m < 2.0) {
            return bad("robot.drive.half_track_m", "expected r/2 < d < 2 m");
        }
        let body = self.true_robot();
        if !body
            .wheel_radius_m
            .iter()
            .all(|r| r.is_finite() && *r > 0.005 && *r < 0.5)
        {
            return bad("body.wheel_radius_m", "expected 5 mm – 0.5 m");
        }
        if !(body.wheel_separation_m > body.wheel_radius_m[0] && body.wheel_separation_m < 4.0) {
            return bad("body.wheel_separation_m", "expected r < separation < 4 m");
        }
        let chassis = &body.chassis;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(chassis.size_m.iter().all(|v| positive(*v))
            && positive(chassis.mass_kg)
            && positive(chassis.wheel_mass_kg)
            && positive(chassis.caster_radius_m)
            && chassis
                .center_m
                .iter()
                .chain(&chassis.caster_xy_m)
                .all(|v| v.is_finite()))
        {
            return bad("body.chassis", "expected finite sizes and masses > 0");
        }
        let c = &self.controller;
        if !(c.max_accel_mps2 > 0.0 && c.max_angular_accel_rps2 > 0.0) {
            return bad("controller.max_accel_mps2", "expected > 0");
        }
        if !(c.imu_heading_time_constant_s.is_finite() && c.imu_heading_time_constant_s > 0.0) {
            return bad("controller.imu_heading_time_constant_s", "expected > 0 s");
        }
        if !(c.imu_align_s.is_finite() && c.imu_align_s >= 0.0) {
            return bad("controller.imu_align_s", "expected ≥ 0 s");
        }
        Ok(())
    }
}

/// Lidar range noise and dropout. Range σ = `robot.lidar.range_sigma_fraction` × range;
/// quantisation to `robot.lidar.range_step_m` always applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarNoise {
    /// Gaussian range noise on.
    pub enabled: bool,
    /// A constant range bias, m (applied with the noise).
    pub range_bias_m: f64,
    /// Random dropout on.
    pub dropout: bool,
    /// Dropout probability of a perfect return.
    pub dropout_floor: f64,
    /// The return signal `q = reflectivity · cos(incidence)` at which the dropout
    /// probability has risen to 1/e: `p = floor + (1 − floor)·exp(−q / q0)`.
    pub dropout_signal_q0: f64,
}

impl Default for LidarNoise {
    fn default() -> Self {
        Self {
            enabled: true,
            range_bias_m: 0.0,
            dropout: true,
            dropout_floor: 0.002,
            dropout_signal_q0: 0.04,
        }
    }
}

/// IMU errors. White σ from `robot.imu`; biases here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuNoise {
    /// All IMU errors on.
    pub enabled: bool,
    /// Yaw bias random walk, rad/√s (the HI219 has no magnetometer fix indoors).
    pub yaw_bias_walk_rad_per_sqrt_s: f64,
    /// σ of the per-run gyro bias, rad/s (each axis).
    pub gyro_bias_sigma_rps: f64,
    /// σ of the per-run accelerometer bias, m/s² (each axis).
    pub accel_bias_sigma_mps2: f64,
}

impl Default for ImuNoise {
    fn default() -> Self {
        Self {
            enabled: true,
            // 0.05°/√s: the yaw bias wanders ≈ 0.5° in 100 s.
            yaw_bias_walk_rad_per_sqrt_s: 0.05_f64.to_radians(),
            gyro_bias_sigma_rps: 0.05_f64.to_radians(),
            accel_bias_sigma_mps2: 0.02,
        }
    }
}

/// Encoder (wheel radius) scale errors, drawn once per run: the left and right wheels
/// roll `(1 + e_l)`, `(1 + e_r)` times the nominal distance per shaft turn, with
/// `e = c ∓ δ/2`, `c ~ N(0, robot.encoder.distance_sigma_fraction)` (common part) and
/// `δ ~ N(0, differential_sigma_fraction)` (left/right difference).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderNoise {
    /// Scale errors on (quantisation to `robot.encoder.counts_per_rev` always applies).
    pub enabled: bool,
    /// σ of the right-minus-left scale difference.
    pub differential_sigma_fraction: f64,
}

impl Default for EncoderNoise {
    fn default() -> Self {
        Self {
            enabled: true,
            differential_sigma_fraction: 0.0015,
        }
    }
}

/// Short random slip bursts on each wheel (a Poisson process per wheel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipEvents {
    /// Bursts on.
    pub enabled: bool,
    /// Mean bursts per second per wheel.
    pub rate_hz: f64,
    /// Length of a burst, s.
    pub duration_s: f64,
    /// Largest extra slip fraction of a burst (drawn uniformly in (0, max]).
    pub max_extra_slip: f64,
}

impl Default for SlipEvents {
    fn default() -> Self {
        Self {
            enabled: true,
            rate_hz: 0.02,
            duration_s: 0.3,
            max_extra_slip: 0.3,
        }
    }
}

/// The plan follower's limits and gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// Linear acceleration limit, m/s² (ramps avoid wheel hop).
    pub max_accel_mps2: f64,
    /// Angular acceleration limit, rad/s².
    pub max_angular_accel_rps2: f64,
    /// Heading gain, 1/s.
    pub heading_gain: f64,
    /// Cross-track gain, 1/m².
    pub lateral_gain: f64,
    /// A leg ends when less than this distance remains, m.
    pub position_tolerance_m: f64,
    /// A turn ends when less than this angle remains, rad.
    pub heading_tolerance_rad: f64,
    /// Heading from the IMU (its yaw relative to its yaw at the start, smoothed with its
    /// gyro by a complementary filter), distance from the wheels; see `controller.rs`.
    /// Off: wheel odometry alone, so the encoders' left/right scale difference and
    /// wheel slip turn the true path.
    pub imu_heading: bool,
    /// Time constant of that filter, s: faster changes follow the gyro, slower ones the
    /// yaw readings (σ 0.5° each, smoothed to ≈ 1 mrad); the gyro bias leaves `b·τ`.
    pub imu_heading_time_constant_s: f64,
    /// The IMU's zero is the mean of `IMU heading − odometry heading` over this long
    /// once the filter settled, s (a single reading would leave a constant bias of σ).
    pub imu_align_s: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            max_accel_mps2: 0.4,
            max_angular_accel_rps2: 1.5,
            heading_gain: 3.0,
            lateral_gain: 20.0,
            position_tolerance_m: 0.0005,
            heading_tolerance_rad: 0.001,
            imu_heading: true,
            imu_heading_time_constant_s: 0.25,
            imu_align_s: 2.0,
        }
    }
}
