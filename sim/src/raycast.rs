//! The lidar's view of the scene: a dedicated static parry scene, cast ray by ray.
//!
//! The scene is static, so the lidar does not go through rapier's query pipeline (which
//! would also see the robot itself): the room is one `Cuboid` cast from inside
//! (`solid = false`), the boxes one `Compound` of cuboids (its BVH finds the box, the
//! hit's `subshape` names it), each mesh its own `TriMesh`. Measured on this
//! machine, this layout casts at ~2.5× the speed of casting triangles for the planar surfaces. Casting is
//! `f32` (parry); callers compute the hit point in `f64` from origin + dir · toi.

use nalgebra::Vector3;
use parry3d::math::{Pose, Vector};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{Compound, Cuboid, SharedShape, TriMesh};
use scantwin_scenes::{Shape, Solid};

use crate::SimError;
use crate::convert::{array_to_physics, pose_to_physics, vector_from_physics, vector_to_physics};

/// A ray's first hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Hit {
    /// Distance along the (unit) ray, m.
    pub(crate) distance_m: f64,
    /// |cos| of the angle between the ray and the surface normal.
    pub(crate) cos_incidence: f64,
    /// Reflectivity of the solid hit, 0–1.
    pub(crate) reflectivity: f64,
}

/// The static scene as the lidar sees it.
pub(crate) struct LidarScene {
    rooms: Vec<(Pose, Cuboid, f64)>,
    boxes: Option<(Compound, Vec<f64>)>,
    meshes: Vec<(TriMesh, f64)>,
}

impl std::fmt::Debug for LidarScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LidarScene")
            .field("rooms", &self.rooms.len())
            .field("boxes", &self.boxes.as_ref().map_or(0, |b| b.1.len()))
            .field("meshes", &self.meshes.len())
            .finish()
    }
}

impl LidarScene {
    /// The scene of these solids.
    pub(crate) fn new(solids: &[Solid]) -> Result<Self, SimError> {
        let mut rooms = Vec::new();
        let mut cuboids = Vec::new();
        let mut box_reflectivity = Vec::new();
        let mut meshes = Vec::new();
        for solid in solids {
            match &solid.shape {
                Shape::Room { min_m, max_m } => {
                    let center = [0, 1, 2].map(|i| (min_m[i] + max_m[i]) / 2.0);
                    let half = [0, 1, 2].map(|i| (max_m[i] - min_m[i]) / 2.0);
                    rooms.push((
                        Pose::from_translation(array_to_physics(center)),
                        Cuboid::new(array_to_physics(half)),
                        solid.reflectivity,
                    ));
                }
                Shape::Cuboid {
                    world_from_box,
                    half_extents_m,
                } => {
                    cuboids.push((
                        pose_to_physics(world_from_box),
                        SharedShape::cuboid(
                            half_extents_m[0] as f32,
                            half_extents_m[1] as f32,
                            half_extents_m[2] as f32,
                        ),
                    ));
                    box_reflectivity.push(solid.reflectivity);
                }
                Shape::TriMesh {
                    vertices_m,
                    triangles,
                } => {
                    let vertices = vertices_m.iter().map(|v| array_to_physics(*v)).collect();
                    let mesh = TriMesh::new(vertices, triangles.clone()).map_err(|e| {
                        SimError::InvalidSolid {
                            solid: solid.name.clone(),
                            message: format!("cannot build a triangle mesh: {e:?}"),
                        }
                    })?;
                    meshes.push((mesh, solid.reflectivity));
                }
            }
        }
        let boxes = (!cuboids.is_empty()).then(|| (Compound::new(cuboids), box_reflectivity));
        Ok(Self {
            rooms,
            boxes,
            meshes,
        })
    }

    /// The first hit of the ray from `origin` along the unit vector `dir` within
    /// `max_distance_m`.
    pub(crate) fn cast(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        max_distance_m: f64,
    ) -> Option<Hit> {
        let ray = Ray::new(vector_to_physics(origin), vector_to_physics(dir));
        let mut best: Option<(f32, Vector, f64)> = None;
        let mut reach = max_distance_m as f32;
        for (pose, cuboid, reflectivity) in &self.rooms {
            if let Some(hit) = cuboid.cast_ray_and_get_normal(pose, &ray, reach, false) {
                reach = hit.time_of_impact;
                best = Some((hit.time_of_impact, hit.normal, *reflectivity));
            }
        }
        if let Some((compound, reflectivity)) = &self.boxes
            && let Some(hit) = compound.cast_local_ray_and_get_normal(&ray, reach, true)
        {
            reach = hit.time_of_impact;
            let r = reflectivity
                .get(hit.subshape as usize)
                .copied()
                .unwrap_or(0.5);
            best = Some((hit.time_of_impact, hit.normal, r));
        }
        for (mesh, reflectivity) in &self.meshes {
            if let Some(hit) = mesh.cast_local_ray_and_get_normal(&ray, reach, true) {
                reach = hit.time_of_impact;
                best = Some((hit.time_of_impact, hit.normal, *reflectivity));
            }
        }
        best.map(|(toi, normal, reflectivity)| {
            let n = vector_from_physics(normal);
            let norm = n.norm();
            Hit {
                distance_m: f64::from(toi),
                cos_incidence: if norm > 0.0 {
                    (n.dot(dir) / norm).abs()
                } else {
                    1.0
                },
                reflectivity,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    fn room_and_box() -> Vec<Solid> {
        vec![
            Solid {
                name: "room".into(),
                shape: Shape::Room {
                    min_m: [-1.0, -2.0, 0.0],
                    max_m: [7.0, 2.5, 2.6],
                },
                reflectivity: 0.85,
            },
            Solid {
                name: "cabinet".into(),
                shape: Shape::Cuboid {
                    world_from_box: Isometry3::translation(3.0, 2.1, 0.6),
                    half_extents_m: [0.6, 0.25, 0.6],
                },
                reflectivity: 0.5,
            },
        ]
    }

    #[test]
    fn rays_hit_walls_from_inside_and_the_box_first() {
        let scene = LidarScene::new(&room_and_box()).unwrap();
        let origin = Vector3::new(0.0, 0.0, 0.3);
        let up = scene.cast(&origin, &Vector3::z(), 10.0).unwrap();
        assert!((up.distance_m - 2.3).abs() < 1e-5 && (up.cos_incidence - 1.0).abs() < 1e-6);
        let left = scene.cast(&origin, &Vector3::y(), 10.0).unwrap();
        assert!((left.distance_m - 2.5).abs() < 1e-5 && left.reflectivity == 0.85);
        let from = Vector3::new(3.0, 0.0, 0.6);
        let cabinet = scene.cast(&from, &Vector3::y(), 10.0).unwrap();
        assert!((cabinet.distance_m - 1.85).abs() < 1e-5 && cabinet.reflectivity == 0.5);
        assert!(scene.cast(&origin, &Vector3::x(), 5.0).is_none());
    }
}
