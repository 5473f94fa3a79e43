//! Ground truth derived from the scene's geometry: named planes and room dimensions.

use nalgebra::{Point3, Vector3};
use scantwin_core::truth::{TruthDimension, TruthPlane};

use crate::Scene;

impl Scene {
    /// The scene's named planes: first the room's six (normals into the room):
    /// `floor`, `ceiling`, `wall_x_min`, `wall_x_max`, `wall_y_min`, `wall_y_max`;
    /// then each box's `truth_faces` as `<box>_<face>` (outward normals), then each
    /// ramp's sloped top as `<ramp>_surface` (normal up and back), its landing as
    /// `<ramp>_landing` and its slope down as `<ramp>_descent`, where it has them.
    pub fn truth_planes(&self) -> Vec<TruthPlane> {
        let mut planes = self.room_planes();
        for b in &self.boxes {
            let world_from_box = b.world_from_box();
            let half = b.half_extents_m();
            for face in &b.truth_faces {
                let n_box = Vector3::from(face.normal_in_box());
                let normal = world_from_box.rotation * n_box;
                let on_face =
                    world_from_box * Point3::from(n_box.component_mul(&Vector3::from(half)));
                planes.push(TruthPlane {
                    name: format!("{}_{}", b.name, face.name()),
                    normal: normal.into(),
                    offset_m: normal.dot(&on_face.coords),
                });
            }
        }
        for r in &self.ramps {
            let floor_z_m = self.room.min_m[2];
            let (landing, descent) = r.landing_and_descent(floor_z_m);
            let faces = [
                ("surface", Some(r.surface(floor_z_m))),
                ("landing", landing),
                ("descent", descent),
            ];
            for (face, plane) in faces {
                if let Some((normal, point)) = plane {
                    planes.push(TruthPlane {
                        name: format!("{}_{face}", r.name),
                        normal,
                        offset_m: Vector3::from(normal).dot(&Vector3::from(point)),
                    });
                }
            }
        }
        planes
    }

    /// The floor: level at `min_m`'s z, or tilted ([`crate::Room::floor_z_at`]).
    fn floor_plane(&self) -> TruthPlane {
        let [gx, gy] = self.room.floor_gradient();
        let normal = Vector3::new(-gx, -gy, 1.0).normalize();
        let [cx, cy] = self.room.center_xy_m();
        let center = Vector3::new(cx, cy, self.room.floor_z_at(cx, cy));
        TruthPlane {
            name: "floor".to_owned(),
            normal: normal.into(),
            offset_m: normal.dot(&center),
        }
    }

    fn room_planes(&self) -> Vec<TruthPlane> {
        let (lo, hi) = (self.room.min_m, self.room.max_m);
        let plane = |name: &str, normal: [f64; 3], offset_m: f64| TruthPlane {
            name: name.to_owned(),
            normal,
            offset_m,
        };
        vec![
            self.floor_plane(),
            plane("ceiling", [0.0, 0.0, -1.0], -hi[2]),
            plane("wall_x_min", [1.0, 0.0, 0.0], lo[0]),
            plane("wall_x_max", [-1.0, 0.0, 0.0], -hi[0]),
            plane("wall_y_min", [0.0, 1.0, 0.0], lo[1]),
            plane("wall_y_max", [0.0, -1.0, 0.0], -hi[1]),
        ]
    }

    /// L1 (x extent), L2 (y extent), L3 (z extent) of the room; over a tilted floor L3
    /// is the height at the room's centre (measured along the plumb walls).
    pub fn truth_dimensions(&self) -> Vec<TruthDimension> {
        let (lo, hi) = (self.room.min_m, self.room.max_m);
        let [cx, cy] = self.room.center_xy_m();
        let dim = |name: &str, a: &str, b: &str, distance_m: f64| TruthDimension {
            name: name.to_owned(),
            planes: [a.to_owned(), b.to_owned()],
            distance_m,
        };
        vec![
            dim("L1", "wall_x_min", "wall_x_max", hi[0] - lo[0]),
            dim("L2", "wall_y_min", "wall_y_max", hi[1] - lo[1]),
            dim(
                "L3",
                "floor",
                "ceiling",
                hi[2] - self.room.floor_z_at(cx, cy),
            ),
        ]
    }
}
