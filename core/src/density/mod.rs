//! Point-cloud density (paper Eq. 18): the mean distance from each point to its nearest
//! other point, with a kd-tree.

mod kd_tree;
mod mean_nearest_neighbour;

pub use kd_tree::KdTree;
pub use mean_nearest_neighbour::{
    mean_nearest_neighbour_distance, mean_nearest_neighbour_distance_brute_force,
    nearest_neighbour_distances,
};
