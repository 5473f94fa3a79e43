//! Deskew and assembly: every valid beam placed with the pose at its own instant
//! (paper Eq. 14, `p_W = A (R p_L + T1)`), streamed out as world points; optional voxel
//! downsampling; the streaming pipeline recording → points; and, apart from it, the
//! scoring of a map against truth (`TruthScore`: the trajectory and every point).

mod assembler;
mod cloud_error;
mod cloud_point;
mod mapper;
mod truth_score;
mod voxel_grid;

pub use assembler::{Assembler, AssemblerStats, PoseMode};
pub use cloud_error::{CloudError, CloudErrorAccumulator};
pub use cloud_point::CloudPoint;
pub use mapper::{MapReport, Mapper, MapperConfig};
pub use truth_score::TruthScore;
pub use voxel_grid::VoxelGrid;
