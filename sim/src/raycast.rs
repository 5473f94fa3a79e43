//! The lidar's view of the scene: a dedicated static scene, cast ray by ray, each ray
//! of a fan after the part its predecessor hit.
//!
//! The scene is static, so the lidar does not go through rapier's query pipeline (which
//! would also see the robot itself): the room is one parry `Cuboid` cast from inside
//! (its exit face found directly from the direction's signs, [`room_exit`]), the boxes
//! one parry `Compound` of cuboids (its BVH finds the box, the hit's `subshape` names
//! it), each mesh a [`MeshBvh`] built once over its parry `TriMesh`'s triangles (a
//! 4-wide SAH tree with SIMD box and triangle tests, parry's triangle test bit for bit;
//! see `bvh.rs`). Measured on this machine, the room-and-boxes layout casts at ~2.5× the
//! speed of casting triangles for the planar surfaces. A fan's neighbouring beams
//! mostly hit the same room or box, so the part the previous beam hit is cast first and
//! its distance bounds the BVH searches ([`LidarScene::cast`]); the BVHs are searched
//! without normals and the one part hit gives the normal. Measured (lab scene,
//! push-broom fans, CPU time of 5 M casts with the fan generation): 0.49 s → 0.42 s. A
//! mesh triangle is not tried first: neighbouring beams mostly hit different triangles
//! of a fine mesh, and trying the previous one first measured slower than the mesh
//! BVH's nearest-first search alone. Against a 398 172-triangle room-and-sphere mesh on
//! one thread, side by side with Open3D's Embree on the same rays (six interleaved
//! rounds, `scripts/bench-rays.sh`'s mesh and rays, on a machine shared with other
//! builds), parry's `TriMesh` cast 0.31–0.42× Embree's rays per second for random rays
//! and 0.53–0.76× for scan fans, the mesh BVH 0.78–0.84× and 0.90–1.11×: random rays
//! wait on memory (the tree and triangles, ~20 MB, do not fit the caches). Casting is
//! `f32`; callers compute the hit point in `f64` from origin + dir · toi.

use nalgebra::Vector3;
use parry3d::math::{Pose, Vector};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{CompositeShapeRef, Compound, Cuboid, SharedShape, TriMesh};
use scantwin_scenes::{Shape, Solid};

use crate::SimError;
use crate::bvh::MeshBvh;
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
    /// The part hit: the next ray of a fan tries it first ([`LidarScene::cast`]).
    pub(crate) part: Part,
}

/// One surface piece of the lidar's scene: a room, a box, a mesh's triangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Part {
    /// Room `i` (of [`LidarScene::rooms`]).
    Room(usize),
    /// Box `i` of the boxes' compound.
    Box(u32),
    /// Triangle `t` of mesh `m`.
    Triangle(usize, u32),
}

/// The static scene as the lidar sees it.
pub(crate) struct LidarScene {
    rooms: Vec<(Pose, Cuboid, f64)>,
    boxes: Option<(Compound, Vec<f64>)>,
    meshes: Vec<(MeshBvh, f64)>,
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

/// The best hit so far: time of impact, the normal (any length, either side) and the
/// part.
type Best = Option<(f32, Vector, Part)>;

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
                    let bvh = MeshBvh::new(&mesh).ok_or_else(|| SimError::InvalidSolid {
                        solid: solid.name.clone(),
                        message: format!(
                            "{} triangles: at most {} can be ray cast",
                            triangles.len(),
                            crate::bvh::MAX_TRIANGLES - 1
                        ),
                    })?;
                    meshes.push((bvh, solid.reflectivity));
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
    ///
    /// `hint` is the part the previous ray of a fan hit (`None` for a lone ray): it is
    /// tried first (unless it is a mesh's triangle), and its distance bounds every
    /// other search, so the boxes' and the meshes' BVHs are entered only where
    /// something nearer could be. The result is the nearest hit whatever the hint (a
    /// hint only decides between parts hit at exactly the same distance). The BVHs are
    /// traversed without normals; the one part hit gives the normal afterwards.
    pub(crate) fn cast(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        max_distance_m: f64,
        hint: Option<Part>,
    ) -> Option<Hit> {
        let ray = Ray::new(vector_to_physics(origin), vector_to_physics(dir));
        let mut best: Best = None;
        let mut reach = max_distance_m as f32;
        // A mesh's triangle is not tried first: fan beams a few centimetres apart
        // mostly hit different triangles of a fine mesh, and the BVH's nearest-first
        // traversal reaches the one hit about as soon as the hint would bound it.
        if let Some(part) = hint.filter(|p| !matches!(p, Part::Triangle(..)))
            && let Some((toi, normal)) = self.cast_part(part, &ray, reach)
        {
            reach = toi;
            best = Some((toi, normal, part));
        }
        for i in 0..self.rooms.len() {
            if hint != Some(Part::Room(i))
                && let Some((toi, normal)) = self.cast_part(Part::Room(i), &ray, reach)
                && (best.is_none() || toi < reach)
            {
                reach = toi;
                best = Some((toi, normal, Part::Room(i)));
            }
        }
        if let Some((compound, _)) = &self.boxes
            && let Some((i, toi)) = CompositeShapeRef(compound).cast_local_ray(&ray, reach, true)
            && toi < reach
            && let Some((toi, normal)) = self.cast_part(Part::Box(i), &ray, f32::MAX)
        {
            reach = toi;
            best = Some((toi, normal, Part::Box(i)));
        }
        for (m, (bvh, _)) in self.meshes.iter().enumerate() {
            if let Some((t, toi, normal)) = bvh.cast(ray.origin, ray.dir, reach) {
                reach = toi;
                best = Some((toi, normal, Part::Triangle(m, t)));
            }
        }
        best.map(|(toi, normal, part)| {
            let n = vector_from_physics(normal);
            let norm = n.norm();
            Hit {
                distance_m: f64::from(toi),
                cos_incidence: if norm > 0.0 {
                    (n.dot(dir) / norm).abs()
                } else {
                    1.0
                },
                reflectivity: self.reflectivity(part),
                part,
            }
        })
    }

    /// The ray against one part alone: its time of impact within `reach` and its normal.
    fn cast_part(&self, part: Part, ray: &Ray, reach: f32) -> Option<(f32, Vector)> {
        match part {
            Part::Room(i) => {
                let (pose, cuboid, _) = self.rooms.get(i)?;
                room_exit(pose, cuboid, ray, reach).or_else(|| {
                    let hit = cuboid.cast_ray_and_get_normal(pose, ray, reach, false)?;
                    Some((hit.time_of_impact, hit.normal))
                })
            }
            Part::Box(i) => {
                let (pose, shape) = self.boxes.as_ref()?.0.shapes().get(i as usize)?;
                let hit = shape.cast_ray_and_get_normal(pose, ray, reach, true)?;
                Some((hit.time_of_impact, hit.normal))
            }
            Part::Triangle(m, t) => {
                let bvh = &self.meshes.get(m)?.0;
                let toi = bvh.cast_triangle(t, ray.origin, ray.dir, reach)?;
                Some((toi, bvh.scaled_normal(t)?))
            }
        }
    }

    /// The reflectivity of the solid a part belongs to.
    fn reflectivity(&self, part: Part) -> f64 {
        match part {
            Part::Room(i) => self.rooms.get(i).map(|r| r.2),
            Part::Box(i) => self
                .boxes
                .as_ref()
                .and_then(|(_, r)| r.get(i as usize).copied()),
            Part::Triangle(m, _) => self.meshes.get(m).map(|m| m.1),
        }
        .unwrap_or(0.5)
    }
}

/// Where a ray from inside an axis-aligned room (a cuboid whose pose is a
/// translation, as rooms are built) leaves it: the nearest of the three faces the
/// direction points at, and that face's axis as the normal. `None` when the origin is
/// not inside (then the general cast decides) or the exit is beyond `reach`.
fn room_exit(pose: &Pose, cuboid: &Cuboid, ray: &Ray, reach: f32) -> Option<(f32, Vector)> {
    let local = ray.origin - pose.translation;
    let half = cuboid.half_extents;
    let (o, d, h) = (local.to_array(), ray.dir.to_array(), half.to_array());
    if (0..3).any(|k| o[k].abs() > h[k]) {
        return None;
    }
    let mut best = (f32::MAX, 0);
    for k in 0..3 {
        let t = if d[k] > 0.0 {
            (h[k] - o[k]) / d[k]
        } else if d[k] < 0.0 {
            (-h[k] - o[k]) / d[k]
        } else {
            continue;
        };
        if t < best.0 {
            best = (t, k);
        }
    }
    let mut normal = [0.0; 3];
    normal[best.1] = 1.0;
    (best.0 <= reach).then(|| (best.0.max(0.0), Vector::from_array(normal)))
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
        let up = scene.cast(&origin, &Vector3::z(), 10.0, None).unwrap();
        assert!((up.distance_m - 2.3).abs() < 1e-5 && (up.cos_incidence - 1.0).abs() < 1e-6);
        let left = scene.cast(&origin, &Vector3::y(), 10.0, None).unwrap();
        assert!((left.distance_m - 2.5).abs() < 1e-5 && left.reflectivity == 0.85);
        let from = Vector3::new(3.0, 0.0, 0.6);
        let cabinet = scene.cast(&from, &Vector3::y(), 10.0, None).unwrap();
        assert!((cabinet.distance_m - 1.85).abs() < 1e-5 && cabinet.reflectivity == 0.5);
        assert!(scene.cast(&origin, &Vector3::x(), 5.0, None).is_none());
    }
}
