//! One revolution of the 2D lidar, as ROS `sensor_msgs/LaserScan`.

use serde::{Deserialize, Serialize};

/// One revolution of the lidar in the lidar frame's convention (`docs/model.md`): beam `i` has
/// scan angle `angle_min + i·angle_increment` about L's +x (from +y toward +z) and was
/// measured at `stamp_ns + i·time_increment`.
///
/// The float fields are `f32` because the recording (ROS `LaserScan`) carries them so;
/// keeping the same precision here makes a recording round trip exact, and every
/// consumer computes beam angles and times through the same methods.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LidarScan {
    /// Time of the first beam, ns.
    pub stamp_ns: i64,
    /// Angle of the first beam, rad.
    pub angle_min_rad: f32,
    /// Angle of the last beam, rad.
    pub angle_max_rad: f32,
    /// Angle between consecutive beams, rad.
    pub angle_increment_rad: f32,
    /// Time between consecutive beams (1 / sample rate), s.
    pub time_increment_s: f32,
    /// Time between two scans, s.
    pub scan_time_s: f32,
    /// Shortest valid range, m.
    pub range_min_m: f32,
    /// Longest valid range, m.
    pub range_max_m: f32,
    /// Ranges, m; a beam with no return is `NaN` (ROS also allows ±inf or out-of-limits).
    pub ranges_m: Vec<f32>,
    /// Intensities (device units), empty when the device has none (the X4).
    pub intensities: Vec<f32>,
}

impl LidarScan {
    /// Number of beams.
    pub fn len(&self) -> usize {
        self.ranges_m.len()
    }

    /// Whether the scan has no beams.
    pub fn is_empty(&self) -> bool {
        self.ranges_m.is_empty()
    }

    /// Scan angle of beam `i`, rad.
    pub fn beam_angle_rad(&self, i: usize) -> f64 {
        f64::from(self.angle_min_rad) + i as f64 * f64::from(self.angle_increment_rad)
    }

    /// Time beam `i` was measured, ns.
    pub fn beam_stamp_ns(&self, i: usize) -> i64 {
        self.stamp_ns + round_to_i64(i as f64 * f64::from(self.time_increment_s) * 1e9)
    }

    /// Whether beam `i` carries a valid return (finite and within the range limits).
    pub fn is_valid(&self, i: usize) -> bool {
        let r = self.ranges_m[i];
        r.is_finite() && r >= self.range_min_m && r <= self.range_max_m
    }

    /// `(index, angle_rad, range_m, stamp_ns)` of every valid beam.
    pub fn valid_beams(&self) -> impl Iterator<Item = (usize, f64, f64, i64)> + '_ {
        (0..self.len()).filter(|&i| self.is_valid(i)).map(|i| {
            (
                i,
                self.beam_angle_rad(i),
                f64::from(self.ranges_m[i]),
                self.beam_stamp_ns(i),
            )
        })
    }

    /// Time of the last beam, ns.
    pub fn end_stamp_ns(&self) -> i64 {
        self.beam_stamp_ns(self.len().saturating_sub(1))
    }
}

/// `x.round() as i64` (half away from zero, saturating, NaN to 0) without the libm call
/// `round` is on x86-64 without SSE4.1 (once per beam): truncate, then step away from
/// zero if the remainder, exact in floating point, is at least a half.
#[inline]
fn round_to_i64(x: f64) -> i64 {
    let truncated = x as i64;
    let remainder = x - truncated as f64;
    if remainder >= 0.5 {
        truncated.saturating_add(1)
    } else if remainder <= -0.5 {
        truncated.saturating_sub(1)
    } else {
        truncated
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beam_angles_and_times_follow_the_increments() {
        let scan = LidarScan {
            stamp_ns: 1_000_000_000,
            angle_min_rad: -1.0,
            angle_max_rad: 1.0,
            angle_increment_rad: 0.5,
            time_increment_s: 2e-4,
            range_min_m: 0.12,
            range_max_m: 10.0,
            ranges_m: vec![1.0, f32::NAN, 0.05, 11.0, 9.0],
            ..Default::default()
        };
        assert_eq!(scan.beam_angle_rad(4), 1.0);
        assert_eq!(scan.beam_stamp_ns(3), 1_000_600_000);
        let valid: Vec<usize> = scan.valid_beams().map(|b| b.0).collect();
        assert_eq!(valid, vec![0, 4]);
        assert_eq!(scan.end_stamp_ns(), 1_000_800_000);
    }

    #[test]
    fn round_to_i64_equals_round_then_cast() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            1e300,
            -1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            4_503_599_627_370_495.5,
            9.3e18,
            -9.3e18,
        ];
        values.extend(
            [0.5_f64, 1.5, 2.5]
                .iter()
                .flat_map(|v| [v.next_up(), v.next_down()]),
        );
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            values.push((x >> 11) as f64 / (1_u64 << 53) as f64 * 2e8 - 1e8);
            values.push(f64::from((x >> 40) as u32) / 4.0 - 1e6);
        }
        for v in values {
            assert_eq!(round_to_i64(v), v.round() as i64, "{v:e}");
        }
    }
}
