//! One revolution of the 2D lidar, as ROS `sensor_msgs/LaserScan`.

use serde::{Deserialize, Serialize};

/// One revolution of the lidar in the lidar frame's convention (`docs/model.md`): beam `i` has
/// a scan angle about L's +x (from +y toward +z) and a time of its own.
///
/// A scan on a grid (a simulated grid lidar, a `LaserScan` from a recording) leaves
/// [`LidarScan::angles_rad`] and [`LidarScan::time_offsets_s`] empty: beam `i` has angle
/// `angle_min + i·angle_increment` and was measured at `stamp_ns + i·time_increment`. A
/// revolution kept as a device measured it (the X4: samples at the head's angle of the
/// moment, corrected by their own range) holds every sample's angle and time offset in
/// those two vectors, one per range, and the grid fields only summarise it (first and last
/// angle, mean increment, sample period) for a `LaserScan` viewer. Every consumer takes
/// angles and times through [`LidarScan::beam_angle_rad`] and
/// [`LidarScan::beam_stamp_ns`], so both kinds place alike.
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
    /// Each sample's own (corrected) scan angle, rad; empty for a scan on the grid.
    pub angles_rad: Vec<f32>,
    /// Each sample's time after `stamp_ns`, s; empty for a scan on the grid.
    pub time_offsets_s: Vec<f32>,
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

    /// Whether the scan holds every sample's own angle and time (else it is on the grid).
    pub fn has_sample_angles(&self) -> bool {
        !self.angles_rad.is_empty()
    }

    /// Scan angle of beam `i`, rad.
    pub fn beam_angle_rad(&self, i: usize) -> f64 {
        match self.angles_rad.get(i) {
            Some(&angle) => f64::from(angle),
            None => f64::from(self.angle_min_rad) + i as f64 * f64::from(self.angle_increment_rad),
        }
    }

    /// Time beam `i` was measured, ns.
    pub fn beam_stamp_ns(&self, i: usize) -> i64 {
        let offset_s = match self.time_offsets_s.get(i) {
            Some(&t) => f64::from(t),
            None => i as f64 * f64::from(self.time_increment_s),
        };
        self.stamp_ns + round_to_i64(offset_s * 1e9)
    }

    /// A scan of samples at their own angles and times: `samples` are
    /// `(angle_rad, range_m, time_offset_s)` in the order measured (a range `NaN` for no
    /// return). The grid fields summarise them: `angle_min`/`angle_max` the first and last
    /// angle, `angle_increment` their mean step, `time_increment` the sample period and
    /// `scan_time` the revolution's period, as a `LaserScan` viewer draws them.
    pub fn from_samples(
        stamp_ns: i64,
        samples: impl IntoIterator<Item = (f32, f32, f32)>,
        sample_period_s: f32,
        scan_time_s: f32,
        range_limits_m: (f32, f32),
    ) -> Self {
        let samples = samples.into_iter();
        let capacity = samples.size_hint().0;
        let mut scan = LidarScan {
            stamp_ns,
            time_increment_s: sample_period_s,
            scan_time_s,
            range_min_m: range_limits_m.0,
            range_max_m: range_limits_m.1,
            ranges_m: Vec::with_capacity(capacity),
            angles_rad: Vec::with_capacity(capacity),
            time_offsets_s: Vec::with_capacity(capacity),
            ..Default::default()
        };
        for (angle, range, t) in samples {
            scan.angles_rad.push(angle);
            scan.ranges_m.push(range);
            scan.time_offsets_s.push(t);
        }
        if let (Some(&first), Some(&last)) = (scan.angles_rad.first(), scan.angles_rad.last()) {
            scan.angle_min_rad = first;
            scan.angle_max_rad = last;
            let steps = scan.angles_rad.len().saturating_sub(1).max(1);
            scan.angle_increment_rad = ((f64::from(last) - f64::from(first)) / steps as f64) as f32;
        }
        scan
    }

    /// The scan on a grid of `bins_per_turn` bins over a turn, as a `LaserScan` viewer
    /// needs it and as the YDLidar ROS driver bins a revolution: bin `k` is centred on
    /// `k · 2π / N` (in the sense the samples turn), holds the sample nearest its centre
    /// (returns before none) or `NaN`, and the bins run from the first sample's to the
    /// last's; `time_increment` spreads the samples' time span over the bins. A scan
    /// already on a grid is returned as it is. The grid is a summary: it moves samples
    /// by up to half a bin, and keeps one of two samples in a bin.
    pub fn to_grid(&self, bins_per_turn: usize) -> LidarScan {
        if !self.has_sample_angles() || !self.is_consistent() || self.is_empty() {
            return self.clone();
        }
        let sense = if self.angle_max_rad >= self.angle_min_rad {
            1.0
        } else {
            -1.0
        };
        let bin = sense * std::f64::consts::TAU / bins_per_turn.max(1) as f64;
        let place = |i: usize| {
            let at = self.beam_angle_rad(i) / bin;
            let k = at.round();
            (k as i64, (at - k).abs())
        };
        let (k_first, k_last) = (0..self.len())
            .map(|i| place(i).0)
            .fold((i64::MAX, i64::MIN), |(lo, hi), k| (lo.min(k), hi.max(k)));
        let bins = (k_last - k_first + 1) as usize;
        let mut ranges = vec![f32::NAN; bins];
        let mut best = vec![(false, f64::INFINITY); bins];
        for i in 0..self.len() {
            let (k, off) = place(i);
            let j = (k - k_first) as usize;
            let candidate = (self.is_valid(i), off);
            let better = candidate.0 && !best[j].0 || candidate.0 == best[j].0 && off < best[j].1;
            if better {
                best[j] = candidate;
                ranges[j] = if candidate.0 {
                    self.ranges_m[i]
                } else {
                    f32::NAN
                };
            }
        }
        let span_s = (self.end_stamp_ns() - self.stamp_ns) as f64 * 1e-9;
        let angle_min = k_first as f64 * bin;
        LidarScan {
            stamp_ns: self.stamp_ns,
            angle_min_rad: angle_min as f32,
            angle_max_rad: (angle_min + (bins - 1) as f64 * bin) as f32,
            angle_increment_rad: bin as f32,
            time_increment_s: (span_s / bins.saturating_sub(1).max(1) as f64) as f32,
            scan_time_s: self.scan_time_s,
            range_min_m: self.range_min_m,
            range_max_m: self.range_max_m,
            ranges_m: ranges,
            intensities: Vec::new(),
            angles_rad: Vec::new(),
            time_offsets_s: Vec::new(),
        }
    }

    /// Whether the per-sample vectors, when present, hold one entry per range.
    pub fn is_consistent(&self) -> bool {
        let n = self.ranges_m.len();
        (self.angles_rad.is_empty() || self.angles_rad.len() == n)
            && (self.time_offsets_s.is_empty() || self.time_offsets_s.len() == n)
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
    fn samples_keep_their_own_angles_and_times() {
        let samples = [
            (0.5_f32, 1.0_f32, 0.0_f32),
            (0.52, f32::NAN, 2.1e-4),
            (0.55, 2.0, 4.0e-4),
        ];
        let scan = LidarScan::from_samples(7_000, samples, 2e-4, 0.12, (0.12, 10.0));
        assert!(scan.has_sample_angles() && scan.is_consistent());
        assert_eq!(scan.beam_angle_rad(1), f64::from(0.52_f32));
        assert_eq!(scan.beam_stamp_ns(1), 7_000 + 210_000);
        assert_eq!((scan.angle_min_rad, scan.angle_max_rad), (0.5, 0.55));
        assert!((scan.angle_increment_rad - 0.025).abs() < 1e-7);
        let valid: Vec<usize> = scan.valid_beams().map(|b| b.0).collect();
        assert_eq!(valid, vec![0, 2]);
        // On a grid of 0.01 rad bins: each sample in the bin nearest it.
        let grid = scan.to_grid(628);
        assert!(!grid.has_sample_angles());
        assert_eq!(grid.len(), 6);
        assert_eq!(grid.ranges_m[0], 1.0);
        assert_eq!(grid.ranges_m[5], 2.0);
        assert!(grid.ranges_m[1..5].iter().all(|r| r.is_nan()));
        let mut broken = scan.clone();
        broken.time_offsets_s.pop();
        assert!(!broken.is_consistent());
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
