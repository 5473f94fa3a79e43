//! The error of each assembled point against the true hit of the same beam.

use serde::Serialize;

use super::CloudPoint;
use crate::truth::BeamHits;

/// Summary of per-point cloud errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CloudError {
    /// Points scored.
    pub count: u64,
    /// Root mean square of the point-to-true-hit distance, m.
    pub rms_m: f64,
    /// 95th percentile (nearest rank), m.
    pub p95_m: f64,
    /// Largest distance, m.
    pub max_m: f64,
    /// Points whose beam has no true hit (or no truth message), not scored.
    pub without_truth: u64,
}

/// Accumulates point errors as a cloud streams by. RMS and max are exact in f64; the
/// p95 keeps every error as `f32` (4 bytes a point: 72 MB for 18 M points).
#[derive(Debug, Clone, Default)]
pub struct CloudErrorAccumulator {
    errors_m: Vec<f32>,
    sum_sq_m2: f64,
    max_m: f64,
    without_truth: u64,
}

impl CloudErrorAccumulator {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Scores a point against the true hit of its beam.
    pub fn add(&mut self, point: &CloudPoint, true_hit_m: [f64; 3]) {
        let d = [
            point.position_m[0] - true_hit_m[0],
            point.position_m[1] - true_hit_m[1],
            point.position_m[2] - true_hit_m[2],
        ];
        let error_m = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if !error_m.is_finite() {
            self.without_truth += 1;
            return;
        }
        self.errors_m.push(error_m as f32);
        self.sum_sq_m2 += error_m * error_m;
        self.max_m = self.max_m.max(error_m);
    }

    /// Scores a point against `hits`, the truth of its scan (same stamp), by beam
    /// index; a beam without a true hit is counted, not scored.
    pub fn add_with_hits(&mut self, point: &CloudPoint, hits: &BeamHits) {
        let i = point.beam_index as usize;
        if hits.is_hit(i) {
            self.add(point, hits.hits_m[i]);
        } else {
            self.without_truth += 1;
        }
    }

    /// Counts a point that has no truth to be scored against.
    pub fn add_without_truth(&mut self) {
        self.without_truth += 1;
    }

    /// The summary so far; `None` before any point was scored.
    pub fn summary(&mut self) -> Option<CloudError> {
        let count = self.errors_m.len();
        if count == 0 {
            return None;
        }
        let rank = (count * 95).div_ceil(100).max(1) - 1;
        let (_, p95, _) = self.errors_m.select_nth_unstable_by(rank, f32::total_cmp);
        Some(CloudError {
            count: count as u64,
            rms_m: (self.sum_sq_m2 / count as f64).sqrt(),
            p95_m: f64::from(*p95),
            max_m: self.max_m,
            without_truth: self.without_truth,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f64, beam_index: u32) -> CloudPoint {
        CloudPoint {
            position_m: [x, 0.0, 0.0],
            stamp_ns: 0,
            scan_index: 0,
            beam_index,
        }
    }

    #[test]
    fn rms_p95_and_max_of_known_errors() {
        let mut acc = CloudErrorAccumulator::new();
        // Errors 0.01, 0.02, ..., 1.00 m.
        for i in 1..=100 {
            acc.add(&point(i as f64 * 0.01, 0), [0.0, 0.0, 0.0]);
        }
        let e = acc.summary().unwrap();
        assert_eq!(e.count, 100);
        assert!((e.max_m - 1.0).abs() < 1e-12);
        assert!((e.p95_m - 0.95).abs() < 1e-6);
        let mean_sq: f64 = (1..=100).map(|i| (i as f64 * 0.01).powi(2)).sum::<f64>() / 100.0;
        assert!((e.rms_m - mean_sq.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn beams_without_truth_are_counted_not_scored() {
        let hits = BeamHits {
            stamp_ns: 0,
            hits_m: vec![[1.0, 0.0, 0.0], [f64::NAN; 3]],
        };
        let mut acc = CloudErrorAccumulator::new();
        acc.add_with_hits(&point(1.5, 0), &hits);
        acc.add_with_hits(&point(1.5, 1), &hits);
        acc.add_with_hits(&point(1.5, 7), &hits);
        let e = acc.summary().unwrap();
        assert_eq!((e.count, e.without_truth), (1, 2));
        assert!((e.rms_m - 0.5).abs() < 1e-12);
        assert!(CloudErrorAccumulator::new().summary().is_none());
    }
}
