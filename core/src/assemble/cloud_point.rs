//! One point of the assembled cloud.

use crate::trajectory::StampedPoint;

/// A beam's point in the world, with where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// Position in the world frame, m.
    pub position_m: [f64; 3],
    /// Time the beam was measured, ns.
    pub stamp_ns: i64,
    /// Index of the scan in the stream (0 for the first scan pushed).
    pub scan_index: u64,
    /// Index of the beam in its scan.
    pub beam_index: u32,
}

impl CloudPoint {
    /// The point's position and stamp, without where it came from.
    pub fn stamped(&self) -> StampedPoint {
        StampedPoint {
            position_m: self.position_m,
            stamp_ns: self.stamp_ns,
        }
    }
}
