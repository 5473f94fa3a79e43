//! The keys of `robot.toml`: section, name, kind, unit and default, in file order.
//!
//! One table serves the parser (which keys exist, what each must hold), `robot show`
//! (units, order) and the documentation's key list. The defaults are the reference
//! robot's: [`RobotDescription::default`] and [`Chassis::default`], so a file that sets
//! nothing describes exactly the robot every command uses without `--robot`.

use scantwin_core::robot::RobotDescription;

use super::Chassis;

/// What a key holds and which values are valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Kind {
    /// A finite number > 0.
    Positive,
    /// A finite number ≥ 0.
    NonNegative,
    /// A whole number > 0.
    Count,
    /// One of the named models.
    Model(&'static [&'static str]),
    /// Three finite numbers.
    Vec3,
    /// Three finite numbers, each > 0.
    PositiveVec3,
    /// Three finite angles within ±[`MAX_MOUNT_RAD`].
    Angles,
    /// Two finite numbers.
    Vec2,
    /// A truth value defaulting to the nominal one it names (a number > 0).
    NominalPositive,
    /// A truth value defaulting to the nominal angles.
    NominalAngles,
}

/// Largest mount angle on top of the vertical mounting, rad (what the simulator and the
/// calibration accept).
pub(crate) const MAX_MOUNT_RAD: f64 = 0.5;

/// A key's value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number (f64).
    Number(f64),
    /// A whole number.
    Count(u32),
    /// A model name.
    Text(String),
    /// A 3-vector.
    Vec3([f64; 3]),
    /// A 2-vector.
    Vec2([f64; 2]),
}

/// One key of the schema.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KeySpec {
    pub(crate) section: &'static str,
    pub(crate) key: &'static str,
    pub(crate) kind: Kind,
    pub(crate) unit: &'static str,
}

const fn key(section: &'static str, key: &'static str, kind: Kind, unit: &'static str) -> KeySpec {
    KeySpec {
        section,
        key,
        kind,
        unit,
    }
}

/// The lidar models known.
pub(crate) const LIDAR_MODELS: &[&str] = &["x4"];
/// The lidar's samplings ([`scantwin_core::robot::LidarSampling`]).
pub(crate) const LIDAR_SAMPLINGS: &[&str] = &["device", "grid"];
/// The IMU models known.
pub(crate) const IMU_MODELS: &[&str] = &["hi219"];

/// The sections, in file order.
pub(crate) const SECTIONS: &[&str] = &["drive", "lidar", "imu", "chassis", "truth"];

/// Every key, in file order.
pub(crate) const KEYS: &[KeySpec] = &[
    key("drive", "wheel_radius_m", Kind::Positive, "m"),
    key("drive", "wheel_separation_m", Kind::Positive, "m"),
    key("drive", "left_wheel_radius_multiplier", Kind::Positive, "1"),
    key(
        "drive",
        "right_wheel_radius_multiplier",
        Kind::Positive,
        "1",
    ),
    key("drive", "wheel_separation_multiplier", Kind::Positive, "1"),
    key("drive", "encoder_counts_per_rev", Kind::Count, "counts"),
    key("drive", "encoder_rate_hz", Kind::Positive, "Hz"),
    key(
        "drive",
        "encoder_distance_sigma_fraction",
        Kind::NonNegative,
        "1",
    ),
    key("lidar", "model", Kind::Model(LIDAR_MODELS), ""),
    key("lidar", "xyz_m", Kind::Vec3, "m"),
    key("lidar", "mount_rad", Kind::Angles, "rad"),
    key("lidar", "sampling", Kind::Model(LIDAR_SAMPLINGS), ""),
    key("lidar", "sample_rate_hz", Kind::Positive, "Hz"),
    key("lidar", "scan_rate_hz", Kind::Positive, "Hz"),
    key("lidar", "rate_jitter_fraction", Kind::NonNegative, "1"),
    key("lidar", "rate_drift_fraction", Kind::NonNegative, "1"),
    key(
        "lidar",
        "missed_ring_start_fraction",
        Kind::NonNegative,
        "1",
    ),
    key("lidar", "zero_fraction", Kind::NonNegative, "1"),
    key("lidar", "zero_run_length", Kind::Positive, "samples"),
    key("lidar", "edge_jump_fraction", Kind::NonNegative, "1"),
    key("lidar", "mixed_pixel_fraction", Kind::NonNegative, "1"),
    key("lidar", "range_min_m", Kind::NonNegative, "m"),
    key("lidar", "range_max_m", Kind::Positive, "m"),
    key("lidar", "range_sigma_fraction", Kind::NonNegative, "1"),
    key("lidar", "range_step_m", Kind::NonNegative, "m"),
    key("imu", "model", Kind::Model(IMU_MODELS), ""),
    key("imu", "xyz_m", Kind::Vec3, "m"),
    key("imu", "rpy_rad", Kind::Vec3, "rad"),
    key("imu", "rate_hz", Kind::Positive, "Hz"),
    key("imu", "roll_pitch_sigma_rad", Kind::NonNegative, "rad"),
    key("imu", "yaw_sigma_rad", Kind::NonNegative, "rad"),
    key("imu", "gyro_sigma_rps", Kind::NonNegative, "rad/s"),
    key("imu", "accel_sigma_mps2", Kind::NonNegative, "m/s²"),
    key("chassis", "size_m", Kind::PositiveVec3, "m"),
    key("chassis", "center_m", Kind::Vec3, "m"),
    key("chassis", "mass_kg", Kind::Positive, "kg"),
    key("chassis", "wheel_mass_kg", Kind::Positive, "kg"),
    key("chassis", "caster_xy_m", Kind::Vec2, "m"),
    key("chassis", "caster_radius_m", Kind::Positive, "m"),
    key("truth", "wheel_radius_left_m", Kind::NominalPositive, "m"),
    key("truth", "wheel_radius_right_m", Kind::NominalPositive, "m"),
    key("truth", "wheel_separation_m", Kind::NominalPositive, "m"),
    key("truth", "mount_rad", Kind::NominalAngles, "rad"),
];

/// The default of a key that has one of its own (truth keys default to the nominal,
/// see [`super::RobotSpec`]).
pub(crate) fn default_value(section: &str, key: &str) -> Option<Value> {
    let robot = RobotDescription::default();
    let chassis = Chassis::default();
    let n = Value::Number;
    Some(match (section, key) {
        ("drive", "wheel_radius_m") => n(robot.drive.wheel_radius_m),
        ("drive", "wheel_separation_m") => n(2.0 * robot.drive.half_track_m),
        ("drive", "left_wheel_radius_multiplier") => n(robot.drive.left_radius_multiplier),
        ("drive", "right_wheel_radius_multiplier") => n(robot.drive.right_radius_multiplier),
        ("drive", "wheel_separation_multiplier") => n(1.0),
        ("drive", "encoder_counts_per_rev") => Value::Count(robot.encoder.counts_per_rev),
        ("drive", "encoder_rate_hz") => n(robot.encoder.rate_hz),
        ("drive", "encoder_distance_sigma_fraction") => n(robot.encoder.distance_sigma_fraction),
        ("lidar", "model") => Value::Text(LIDAR_MODELS[0].to_owned()),
        ("lidar", "xyz_m") => Value::Vec3(robot.lidar_mount.lever_arm_m),
        ("lidar", "mount_rad") => Value::Vec3(robot.lidar_mount.angles.to_array()),
        ("lidar", "sampling") => Value::Text(robot.lidar.sampling.name().to_owned()),
        ("lidar", "sample_rate_hz") => n(robot.lidar.sample_rate_hz),
        ("lidar", "scan_rate_hz") => n(robot.lidar.scan_rate_hz),
        ("lidar", "rate_jitter_fraction") => n(robot.lidar.rate_jitter_fraction),
        ("lidar", "rate_drift_fraction") => n(robot.lidar.rate_drift_fraction),
        ("lidar", "missed_ring_start_fraction") => n(robot.lidar.missed_ring_start_fraction),
        ("lidar", "zero_fraction") => n(robot.lidar.zero_fraction),
        ("lidar", "zero_run_length") => n(robot.lidar.zero_run_length),
        ("lidar", "edge_jump_fraction") => n(robot.lidar.edge_jump_fraction),
        ("lidar", "mixed_pixel_fraction") => n(robot.lidar.mixed_pixel_fraction),
        ("lidar", "range_min_m") => n(robot.lidar.range_min_m),
        ("lidar", "range_max_m") => n(robot.lidar.range_max_m),
        ("lidar", "range_sigma_fraction") => n(robot.lidar.range_sigma_fraction),
        ("lidar", "range_step_m") => n(robot.lidar.range_step_m),
        ("imu", "model") => Value::Text(IMU_MODELS[0].to_owned()),
        ("imu", "xyz_m") => Value::Vec3(robot.imu_mount.xyz_m),
        ("imu", "rpy_rad") => Value::Vec3(robot.imu_mount.rpy_rad),
        ("imu", "rate_hz") => n(robot.imu.rate_hz),
        ("imu", "roll_pitch_sigma_rad") => n(robot.imu.roll_pitch_sigma_rad),
        ("imu", "yaw_sigma_rad") => n(robot.imu.yaw_sigma_rad),
        ("imu", "gyro_sigma_rps") => n(robot.imu.gyro_sigma_rps),
        ("imu", "accel_sigma_mps2") => n(robot.imu.accel_sigma_mps2),
        ("chassis", "size_m") => Value::Vec3(chassis.size_m),
        ("chassis", "center_m") => Value::Vec3(chassis.center_m),
        ("chassis", "mass_kg") => n(chassis.mass_kg),
        ("chassis", "wheel_mass_kg") => n(chassis.wheel_mass_kg),
        ("chassis", "caster_xy_m") => Value::Vec2(chassis.caster_xy_m),
        ("chassis", "caster_radius_m") => n(chassis.caster_radius_m),
        _ => return None,
    })
}

/// The key of the schema, if it is one.
pub(crate) fn find(section: &str, key: &str) -> Option<&'static KeySpec> {
    KEYS.iter().find(|k| k.section == section && k.key == key)
}

/// The keys of a section, comma-separated (for "unknown key" messages).
pub(crate) fn keys_of(section: &str) -> String {
    KEYS.iter()
        .filter(|k| k.section == section)
        .map(|k| k.key)
        .collect::<Vec<_>>()
        .join(", ")
}
