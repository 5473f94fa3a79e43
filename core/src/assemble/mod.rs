//! Deskew and assembly: every valid beam placed with the pose at its own instant
//! (paper Eq. 14, `p_W = A (R p_L + T1)`), streamed out as world points; optional voxel
//! downsampling; the error of a cloud against the true hits; and the streaming
//! pipeline recording → points.

mod assembler;
mod cloud_error;
mod cloud_point;
mod mapper;
mod voxel_grid;

pub use assembler::{Assembler, AssemblerStats, PoseMode};
pub use cloud_error::{CloudError, CloudErrorAccumulator};
pub use cloud_point::CloudPoint;
pub use mapper::{MapReport, Mapper, MapperConfig};
pub use voxel_grid::VoxelGrid;
