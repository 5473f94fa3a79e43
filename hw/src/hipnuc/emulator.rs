//! The device side of the HiPNUC IMU, sans-IO: core [`ImuSample`]s in, 0x91 (IMUSOL)
//! frames out at the samples' times, the inverse of [`ImuConfig::to_imu_sample`].
//!
//! # Inverse conversion
//! `acc_g = base_from_imu⁻¹ · a / g`, `gyr_dps = base_from_imu⁻¹ · ω` in deg/s,
//! `quat = orientation · base_from_imu` (`world_from_imu`), the Euler angles of that
//! quaternion in the 0x91 convention `Rz(yaw)·Rx(pitch)·Ry(roll)` (the host uses them only
//! without a quaternion). All as `f32`, as on the wire.
//!
//! # Time
//! A frame is sent once its sample is taken: it is out of the UART `wire_len · 10 / baud`
//! after the sample's stamp (later if the previous frame still occupies the wire). The
//! host driver subtracts that wire time again.

use std::collections::VecDeque;

use nalgebra::{Rotation3, Vector3};
use scantwin_core::sensor::ImuSample;

use super::{Error, Frame, ImuConfig, Imusol, Item};

/// The HI219's default baud rate.
pub const DEFAULT_BAUD: u32 = 115_200;

/// The 0x91 frame for `sample` (see the module docs); `system_time_ms` is the device's
/// clock (the sample's stamp in ms, wrapping).
///
/// ```
/// use nalgebra::{UnitQuaternion, Vector3};
/// use scantwin_core::sensor::ImuSample;
/// use scantwin_hw::hipnuc::{Decoder, ImuConfig, imusol_frame};
/// let sample = ImuSample {
///     stamp_ns: 10_000_000,
///     orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0),
///     orientation_covariance: [0.0; 9],
///     angular_velocity_rps: Vector3::new(0.0, 0.0, 0.3),
///     angular_velocity_covariance: [0.0; 9],
///     linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
///     linear_acceleration_covariance: [0.0; 9],
/// };
/// let config = ImuConfig::default();
/// let mut decoder = Decoder::new();
/// decoder.push(&imusol_frame(&sample, &config)?.to_bytes());
/// let frame = decoder.next().unwrap().unwrap();
/// let back = config.to_imu_sample(sample.stamp_ns, &frame.reading()).unwrap();
/// assert!((back.linear_acceleration_mps2 - sample.linear_acceleration_mps2).norm() < 1e-5);
/// # Ok::<(), scantwin_hw::hipnuc::Error>(())
/// ```
pub fn imusol_frame(sample: &ImuSample, config: &ImuConfig) -> Result<Frame, Error> {
    let imu_from_base: Rotation3<f64> = config.base_from_imu.inverse().to_rotation_matrix();
    let acc = imu_from_base * sample.linear_acceleration_mps2 / config.gravity_mps2;
    let gyr = (imu_from_base * sample.angular_velocity_rps).map(f64::to_degrees);
    let q = sample.orientation * config.base_from_imu;
    let (roll, pitch, yaw) = euler_yaw_pitch_x_roll_y(&q.to_rotation_matrix());
    let f = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    let imusol = Imusol {
        status: 0,
        temperature_c: 25,
        pressure_pa: 101_325.0,
        system_time_ms: (sample.stamp_ns.div_euclid(1_000_000) & 0xFFFF_FFFF) as u32,
        acc_g: f(acc),
        gyr_dps: f(gyr),
        mag_ut: [0.0; 3],
        roll_deg: roll.to_degrees() as f32,
        pitch_deg: pitch.to_degrees() as f32,
        yaw_deg: yaw.to_degrees() as f32,
        quat_wxyz: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
    };
    // One 76-byte item: `Frame::new` refuses only empty, oversized or malformed lists.
    Frame::new(vec![Item::Imusol(imusol)])
}

/// (roll, pitch, yaw) in rad of `R = Rz(yaw)·Rx(pitch)·Ry(roll)`.
fn euler_yaw_pitch_x_roll_y(r: &Rotation3<f64>) -> (f64, f64, f64) {
    let m = r.matrix();
    // R = Rz(y)·Rx(p)·Ry(r): m[(2,1)] = sin p, m[(2,0)] = −cos p sin r, m[(2,2)] = cos p cos r,
    // m[(0,1)] = −sin y cos p, m[(1,1)] = cos y cos p.
    let pitch = m[(2, 1)].clamp(-1.0, 1.0).asin();
    let roll = (-m[(2, 0)]).atan2(m[(2, 2)]);
    let yaw = (-m[(0, 1)]).atan2(m[(1, 1)]);
    (roll, pitch, yaw)
}

/// The emulated IMU: push samples, send what [`ImuEmulator::poll_transmit`] gives at the
/// times [`ImuEmulator::poll_timeout`] asks. It streams whether or not anyone listens, as
/// the device does.
#[derive(Debug)]
pub struct ImuEmulator {
    config: ImuConfig,
    baud: u32,
    queue: VecDeque<(i64, Vec<u8>)>,
    wire_free_ns: i64,
    frames_sent: u64,
}

impl ImuEmulator {
    /// An emulator converting with `config` (the host's), at `baud`.
    pub fn new(config: ImuConfig, baud: u32) -> Self {
        Self {
            config,
            baud,
            queue: VecDeque::new(),
            wire_free_ns: i64::MIN,
            frames_sent: 0,
        }
    }

    /// Frames sent so far.
    pub fn frames_sent(&self) -> u64 {
        self.frames_sent
    }

    /// A simulated sample; its frame leaves at the sample's stamp plus the wire time.
    pub fn push_sample(&mut self, sample: &ImuSample) -> Result<(), Error> {
        let bytes = imusol_frame(sample, &self.config)?.to_bytes();
        let wire_ns = (bytes.len() as f64 * 1e10 / f64::from(self.baud.max(1))).round() as i64;
        let end = sample.stamp_ns.max(self.wire_free_ns) + wire_ns;
        self.wire_free_ns = end;
        self.queue.push_back((end, bytes));
        Ok(())
    }

    /// Appends to `out` every frame due by `now_ns`.
    pub fn poll_transmit(&mut self, now_ns: i64, out: &mut Vec<u8>) {
        while let Some((end, _)) = self.queue.front()
            && *end <= now_ns
        {
            if let Some((_, bytes)) = self.queue.pop_front() {
                out.extend_from_slice(&bytes);
                self.frames_sent += 1;
            }
        }
    }

    /// When the next frame is due.
    pub fn poll_timeout(&self) -> Option<i64> {
        self.queue.front().map(|(end, _)| *end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hipnuc::Decoder;
    use nalgebra::UnitQuaternion;

    fn level(stamp_ns: i64) -> ImuSample {
        ImuSample {
            stamp_ns,
            orientation: UnitQuaternion::identity(),
            orientation_covariance: [0.0; 9],
            angular_velocity_rps: Vector3::zeros(),
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration_mps2: Vector3::new(0.0, 0.0, 9.81),
            linear_acceleration_covariance: [0.0; 9],
        }
    }

    #[test]
    fn decode_of_encode_is_the_sample_in_f32() {
        let sample = ImuSample {
            stamp_ns: 1_230_000_000,
            orientation: UnitQuaternion::from_euler_angles(0.05, -0.02, 2.5),
            angular_velocity_rps: Vector3::new(0.01, -0.2, 0.7),
            linear_acceleration_mps2: Vector3::new(0.3, -0.1, 9.79),
            ..level(1_230_000_000)
        };
        for config in [ImuConfig::default(), ImuConfig::right_forward_up()] {
            let mut decoder = Decoder::new();
            decoder.push(&imusol_frame(&sample, &config).unwrap().to_bytes());
            let frame = decoder.next().unwrap().unwrap();
            let reading = frame.reading();
            let back = config.to_imu_sample(sample.stamp_ns, &reading).unwrap();
            assert!(back.orientation.angle_to(&sample.orientation) < 1e-6);
            assert!((back.angular_velocity_rps - sample.angular_velocity_rps).norm() < 1e-6);
            assert!(
                (back.linear_acceleration_mps2 - sample.linear_acceleration_mps2).norm() < 1e-5
            );
            // Without the quaternion the Euler angles give the same orientation.
            let euler_only = crate::hipnuc::Reading {
                quat_wxyz: None,
                ..reading
            };
            let e = config.to_imu_sample(0, &euler_only).unwrap();
            assert!(e.orientation.angle_to(&sample.orientation) < 1e-5);
        }
    }

    #[test]
    fn frames_leave_after_their_wire_time() {
        let mut emu = ImuEmulator::new(ImuConfig::default(), DEFAULT_BAUD);
        emu.push_sample(&level(0)).unwrap();
        emu.push_sample(&level(1_000_000)).unwrap();
        // 82 bytes at 115200 baud: 7.12 ms; the second waits for the first.
        assert_eq!(emu.poll_timeout(), Some(7_118_056));
        let mut out = Vec::new();
        emu.poll_transmit(7_118_055, &mut out);
        assert!(out.is_empty());
        emu.poll_transmit(7_118_056, &mut out);
        assert_eq!(out.len(), 82);
        assert_eq!(emu.poll_timeout(), Some(2 * 7_118_056));
    }
}
