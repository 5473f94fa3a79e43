//! Plane checks and room measurement (paper §"Accuracy", Eqs. 20–24, Table 3, Fig. 12):
//! filter the cloud, fit planes by RANSAC, pair opposite planes and measure the
//! distance between them with its spread.
//!
//! ```text
//!  Cloud ─► PointSet ─► voxel_downsample ─► remove_statistical_outliers
//!            (SoA f32,                          │
//!             validated)                        ▼
//!                          extract_planes (sequential segment_plane + PCA refit)
//!                                               │
//!            PlaneClass::of ◄───────────────────┤
//!            match_truth_planes / opposite_pairs ► pair_distance ► Spread (boxplot)
//!                                               │
//!                                       measure_room ► Measurement (L1, L2, L3)
//!            inlier_deviations: each plane's inliers' signed distances (Fig. 9)
//! ```
//!
//! Planes follow [`crate::truth::TruthPlane`]: `normal · p = offset_m`, unit normals;
//! fitted normals face the centroid of the cloud (into the room). Everything is
//! deterministic for a seed: samples come from core's seeded SplitMix64 (`crate::rng`).

mod deviation;
mod error;
mod inlier_count;
mod least_squares;
mod outlier_removal;
mod plane;
mod plane_class;
mod plane_pair;
mod point_set;
mod ransac;
mod room_measurement;
mod sequential;
mod spread;
mod truth_match;
mod voxel_downsample;

pub use deviation::inlier_deviations;
pub use error::PlaneError;
pub use least_squares::{LeastSquaresPlane, fit_least_squares, fit_plane};
pub use outlier_removal::{OutlierConfig, OutlierRemoval, remove_statistical_outliers};
pub use plane::Plane;
pub use plane_class::PlaneClass;
pub use plane_pair::{PairDistance, opposite_pairs, pair_distance};
pub use point_set::PointSet;
pub use ransac::{
    HYPOTHESES_PER_PASS, Iterations, PlaneFit, REFIT_CLIP_RMS, RansacConfig, segment_plane,
};
pub use room_measurement::{
    FloorTilt, MeasureConfig, MeasuredDimension, MeasuredPlane, Measurement, PointCounts,
    RoomTruth, measure_room,
};
pub(crate) use sequential::extract_planes_with;
pub use sequential::{ExtractionConfig, extract_planes};
pub use spread::Spread;
pub use truth_match::match_truth_planes;
pub use voxel_downsample::voxel_downsample;
