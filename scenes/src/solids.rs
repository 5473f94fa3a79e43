//! The scene's geometry flattened into [`Solid`]s: the room, boxes, ramps (wedges),
//! stairs (one block per step) and meshes.

use nalgebra::{Isometry3, Vector3};

use crate::geometry::{Shape, Solid};
use crate::scene::{BoxObstacle, Ramp, Room, Scene, Stairs};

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

/// A plane as its outward unit normal and a point on it, m.
pub type PlaneThrough = ([f64; 3], [f64; 3]);

/// How far the tilted floor's slab reaches below the room's floor, m: it never
/// degenerates at its lowest corner.
const TILTED_FLOOR_DEPTH_M: f64 = 0.01;

impl Room {
    /// The out-of-level floor ([`Room::floor_z_at`]) as a convex slab on the room's
    /// floor: eight vertices, twelve triangles counter-clockwise seen from outside.
    pub fn tilted_floor(&self) -> Shape {
        let (lo, hi) = (self.min_m, self.max_m);
        let bottom_m = lo[2] - TILTED_FLOOR_DEPTH_M;
        let corners = [
            [lo[0], lo[1]],
            [hi[0], lo[1]],
            [hi[0], hi[1]],
            [lo[0], hi[1]],
        ];
        let mut vertices_m: Vec<[f64; 3]> =
            corners.iter().map(|c| [c[0], c[1], bottom_m]).collect();
        vertices_m.extend(
            corners
                .iter()
                .map(|c| [c[0], c[1], self.floor_z_at(c[0], c[1])]),
        );
        let mut triangles = vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]];
        for i in 0..4_u32 {
            let j = (i + 1) % 4;
            triangles.push([i, j, j + 4]);
            triangles.push([i, j + 4, i + 4]);
        }
        Shape::TriMesh {
            vertices_m,
            triangles,
        }
    }
}

impl Ramp {
    /// The ramp's profile along its centre line, `(along, height)` from the foot: up
    /// the slope, along the landing, down the descent (or the back face), and back
    /// along the floor to the foot.
    fn profile(&self) -> Vec<(f64, f64)> {
        let (up_m, top_m) = (self.length_m, self.rise_m);
        let mut profile = vec![(0.0, 0.0), (up_m, top_m)];
        if self.landing_m > 0.0 {
            profile.push((up_m + self.landing_m, top_m));
        }
        profile.push((up_m + self.landing_m + self.descent_m, 0.0));
        profile
    }

    /// The ramp's solid: its profile extruded across its width, counter-clockwise seen
    /// from outside, its bottom on the floor at `floor_z_m`. Vertex `2k` is profile
    /// point `k` on the right, `2k + 1` on the left; a plain wedge has six vertices and
    /// eight triangles.
    pub fn wedge(&self, floor_z_m: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let (ahead, left) = ahead_and_left(self.yaw_deg);
        let half_width_m = self.width_m / 2.0;
        let at = |along_m: f64, side_m: f64, z_m: f64| {
            [
                self.start_m[0] + along_m * ahead[0] + side_m * left[0],
                self.start_m[1] + along_m * ahead[1] + side_m * left[1],
                floor_z_m + z_m,
            ]
        };
        let profile = self.profile();
        let vertices = profile
            .iter()
            .flat_map(|&(s, z)| [at(s, -half_width_m, z), at(s, half_width_m, z)])
            .collect();
        let n = profile.len() as u32;
        let (right, left) = (|k: u32| 2 * k, |k: u32| 2 * k + 1);
        let mut triangles = Vec::new();
        for k in 0..n {
            // The face from profile point k to the next: slope, landing, back, bottom.
            let j = (k + 1) % n;
            triangles.push([right(k), right(j), left(j)]);
            triangles.push([right(k), left(j), left(k)]);
        }
        for k in 1..n - 1 {
            triangles.push([right(0), right(k + 1), right(k)]); // right side
            triangles.push([left(0), left(k), left(k + 1)]); // left side
        }
        (vertices, triangles)
    }

    /// The landing's and the descent's outward unit normals and a point on each (the
    /// landing's start, the descent's foot), for the ramps that have them.
    pub fn landing_and_descent(
        &self,
        floor_z_m: f64,
    ) -> (Option<PlaneThrough>, Option<PlaneThrough>) {
        let (ahead, _) = ahead_and_left(self.yaw_deg);
        let point = |along_m: f64, z_m: f64| {
            [
                self.start_m[0] + along_m * ahead[0],
                self.start_m[1] + along_m * ahead[1],
                floor_z_m + z_m,
            ]
        };
        let landing =
            (self.landing_m > 0.0).then(|| ([0.0, 0.0, 1.0], point(self.length_m, self.rise_m)));
        let descent = (self.descent_m > 0.0).then(|| {
            let norm = self.rise_m.hypot(self.descent_m);
            let normal = [
                self.rise_m * ahead[0] / norm,
                self.rise_m * ahead[1] / norm,
                self.descent_m / norm,
            ];
            (
                normal,
                point(self.length_m + self.landing_m + self.descent_m, 0.0),
            )
        });
        (landing, descent)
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
        if self.room.floor_is_tilted() {
            solids.push(Solid {
                name: "room".to_owned(),
                shape: self.room.tilted_floor(),
                reflectivity: self.reflectivity(&self.room.material),
            });
        }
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
