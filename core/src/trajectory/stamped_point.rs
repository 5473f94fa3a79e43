//! [`StampedPoint`]: a world point with the instant its beam was measured.

/// A point in the world frame with its beam's stamp: what the refinement needs of a
/// cloud to move each point with the pose of its own instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPoint {
    /// Position in the world frame, m.
    pub position_m: [f64; 3],
    /// Time the beam was measured, ns.
    pub stamp_ns: i64,
}
