//! The scene's geometry flattened into [`Solid`]s: the room, boxes, ramps (wedges),
//! stairs (one block per step) and meshes.

use nalgebra::{Isometry3, Vector3};

use crate::geometry::{Shape, Solid};
use crate::scene::{BoxObstacle, Ramp, Scene, Stairs};

impl BoxObstacle {
    /// `world_from_box`: the box centre, turned by its yaw.
    pub fn world_from_box(&self) -> Isometry3<f64> {
        Isometry3::new(
            Vector3::from(self.center_m),
            Vector3::z() * self.yaw_deg.to_radians(),
        )
    }

    /// The box's half extents along its own axes, m.
    pub fn half_extents_m(&self) -> [f64; 3] {
        self.size_m.map(|s| s / 2.0)
    }
}

/// Horizontal unit vectors of a heading: ahead and to the left.
pub(crate) fn ahead_and_left(yaw_deg: f64) -> ([f64; 2], [f64; 2]) {
    let (sin, cos) = yaw_deg.to_radians().sin_cos();
    ([cos, sin], [-sin, cos])
}

impl Ramp {
    /// The ramp's wedge: six vertices and eight triangles, counter-clockwise seen from
    /// outside, its bottom on the floor at `floor_z_m`.
    pub fn wedge(&self, floor_z_m: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let (ahead, left) = ahead_and_left(self.yaw_deg);
        let half_width_m = self.width_m / 2.0;
        let at = |along_m: f64, side_m: f64, z_m: f64| {
            [
                self.start_m[0] + along_m * ahead[0] + side_m * left[0],
                self.start_m[1] + along_m * ahead[1] + side_m * left[1],
                z_m,
            ]
        };
        let (length_m, top_m) = (self.length_m, floor_z_m + self.rise_m);
        let vertices = vec![
            at(0.0, -half_width_m, floor_z_m),      // 0 foot, right
            at(0.0, half_width_m, floor_z_m),       // 1 foot, left
            at(length_m, -half_width_m, floor_z_m), // 2 high end, right, bottom
            at(length_m, half_width_m, floor_z_m),  // 3 high end, left, bottom
            at(length_m, -half_width_m, top_m),     // 4 high end, right, top
            at(length_m, half_width_m, top_m),      // 5 high end, left, top
        ];
        let triangles = vec![
            [0, 1, 2], // bottom
            [1, 3, 2],
            [2, 3, 5], // back
            [2, 5, 4],
            [0, 4, 5], // slope
            [0, 5, 1],
            [0, 2, 4], // right side
            [1, 5, 3], // left side
        ];
        (vertices, triangles)
    }

    /// The sloped top's outward unit normal and a point on it (the foot's centre).
    pub fn surface(&self, floor_z_m: f64) -> ([f64; 3], [f64; 3]) {
        let (ahead, _) = ahead_and_left(self.yaw_deg);
        let norm = self.rise_m.hypot(self.length_m);
        let normal = [
            -self.rise_m * ahead[0] / norm,
            -self.rise_m * ahead[1] / norm,
            self.length_m / norm,
        ];
        (normal, [self.start_m[0], self.start_m[1], floor_z_m])
    }
}

impl Stairs {
    /// The steps as (`world_from_step`, half extents): step `i` is a block from the
    /// floor to `(i + 1) · riser_m`, its front `i · tread_m` beyond `start_m`.
    pub fn step_blocks(&self, floor_z_m: f64) -> Vec<(Isometry3<f64>, [f64; 3])> {
        let (ahead, _) = ahead_and_left(self.yaw_deg);
        (0..self.steps)
            .map(|i| {
                let i = f64::from(i);
                let along_m = (i + 0.5) * self.tread_m;
                let height_m = (i + 1.0) * self.riser_m;
                let center = Vector3::new(
                    self.start_m[0] + along_m * ahead[0],
                    self.start_m[1] + along_m * ahead[1],
                    floor_z_m + height_m / 2.0,
                );
                (
                    Isometry3::new(center, Vector3::z() * self.yaw_deg.to_radians()),
                    [self.tread_m / 2.0, self.width_m / 2.0, height_m / 2.0],
                )
            })
            .collect()
    }
}

impl Scene {
    /// The geometry as solids: the room first, then boxes, ramps (one wedge each),
    /// stairs (one cuboid per step, named `<name>[i]`), meshes.
    pub fn solids(&self) -> Vec<Solid> {
        let floor_z_m = self.room.min_m[2];
        let mut solids = vec![Solid {
            name: "room".to_owned(),
            shape: Shape::Room {
                min_m: self.room.min_m,
                max_m: self.room.max_m,
            },
            reflectivity: self.reflectivity(&self.room.material),
        }];
        for b in &self.boxes {
            solids.push(Solid {
                name: b.name.clone(),
                shape: Shape::Cuboid {
                    world_from_box: b.world_from_box(),
                    half_extents_m: b.half_extents_m(),
                },
                reflectivity: self.reflectivity(&b.material),
            });
        }
        for r in &self.ramps {
            let (vertices_m, triangles) = r.wedge(floor_z_m);
            solids.push(Solid {
                name: r.name.clone(),
                shape: Shape::TriMesh {
                    vertices_m,
                    triangles,
                },
                reflectivity: self.reflectivity(&r.material),
            });
        }
        for s in &self.stairs {
            let reflectivity = self.reflectivity(&s.material);
            for (i, (world_from_box, half_extents_m)) in
                s.step_blocks(floor_z_m).into_iter().enumerate()
            {
                solids.push(Solid {
                    name: format!("{}[{i}]", s.name),
                    shape: Shape::Cuboid {
                        world_from_box,
                        half_extents_m,
                    },
                    reflectivity,
                });
            }
        }
        for (m, geometry) in self.meshes.iter().zip(&self.mesh_geometry) {
            solids.push(Solid {
                name: m.name.clone(),
                shape: Shape::TriMesh {
                    vertices_m: geometry.vertices_m.clone(),
                    triangles: geometry.triangles.clone(),
                },
                reflectivity: self.reflectivity(&m.material),
            });
        }
        solids
    }
}
