//! Validation after the serde parse: every number finite and in range, every reference
//! resolved, every element inside the room, the robot's start and path clear.
//!
//! Each check fails with [`SceneError::Invalid`] naming the key (`box[1].size_m`) and
//! what was expected; the first failure is reported.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Point3, Vector3};

use crate::SceneError;
use crate::plan::PlanSegment;
use crate::scene::Scene;
use crate::solids::ahead_and_left;

/// How far (m) an element may poke out of the room and still count as inside:
/// forgiveness for rounding in rotated corners.
const ROOM_TOLERANCE_M: f64 = 1e-6;

/// A solid blocks the robot where it reaches below this height above the floor, m. The
/// robot's path and start are checked as its centre point against the footprints of
/// such solids (boxes, stairs, and meshes by their bounding box); ramps are drivable.
pub const BLOCKING_HEIGHT_M: f64 = 0.3;

/// The steepest floor tilt a scene may declare, per axis, mrad (about 2.9°).
pub const MAX_FLOOR_TILT_MRAD: f64 = 50.0;

/// The plan is checked at poses at most this far apart, m …
const PATH_STEP_M: f64 = 0.05;
/// … and at most this far apart in heading, rad.
const PATH_STEP_RAD: f64 = 0.035;

type Check = Result<(), SceneError>;

pub(crate) struct Validator<'a> {
    origin: &'a str,
    scene: &'a Scene,
}

impl<'a> Validator<'a> {
    pub(crate) fn new(scene: &'a Scene, origin: &'a str) -> Self {
        Validator { origin, scene }
    }

    fn fail(&self, key: impl Into<String>, message: impl Into<String>) -> Check {
        Err(SceneError::invalid(self.origin, key, message))
    }

    fn finite(&self, key: &str, value: f64) -> Check {
        if value.is_finite() {
            Ok(())
        } else {
            self.fail(key, format!("expected a finite number, got {value:?}"))
        }
    }

    fn finite_all(&self, key: &str, values: &[f64]) -> Check {
        if values.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            self.fail(
                key,
                format!("expected every component finite, got {values:?}"),
            )
        }
    }

    fn positive(&self, key: &str, value: f64) -> Check {
        self.finite(key, value)?;
        if value > 0.0 {
            Ok(())
        } else {
            self.fail(key, format!("expected > 0, got {value:?}"))
        }
    }

    fn positive_all(&self, key: &str, values: &[f64]) -> Check {
        self.finite_all(key, values)?;
        if values.iter().all(|v| *v > 0.0) {
            Ok(())
        } else {
            self.fail(key, format!("expected every component > 0, got {values:?}"))
        }
    }

    fn non_negative(&self, key: &str, value: f64) -> Check {
        self.finite(key, value)?;
        if value >= 0.0 {
            Ok(())
        } else {
            self.fail(key, format!("expected ≥ 0, got {value:?}"))
        }
    }

    fn non_zero(&self, key: &str, value: f64) -> Check {
        self.finite(key, value)?;
        if value != 0.0 {
            Ok(())
        } else {
            self.fail(key, "expected a non-zero value, got 0")
        }
    }

    fn material(&self, key: &str, name: &str) -> Check {
        if self.scene.materials.contains_key(name) {
            return Ok(());
        }
        let known = if self.scene.materials.is_empty() {
            "the scene has no [materials]".to_owned()
        } else {
            let names: Vec<_> = self
                .scene
                .materials
                .keys()
                .map(|k| format!("`{k}`"))
                .collect();
            format!("expected one of {}", names.join(", "))
        };
        self.fail(key, format!("unknown material `{name}`, {known}"))
    }

    /// Every point inside the room (within [`ROOM_TOLERANCE_M`]).
    fn inside_room(&self, key: &str, what: &str, points: &[[f64; 3]]) -> Check {
        let (lo, hi) = (self.scene.room.min_m, self.scene.room.max_m);
        for p in points {
            if (0..3).any(|k| p[k] < lo[k] - ROOM_TOLERANCE_M || p[k] > hi[k] + ROOM_TOLERANCE_M) {
                return self.fail(
                    key,
                    format!(
                        "expected {what} inside the room {lo:?}–{hi:?}, but it reaches {:?}",
                        p.map(|c| (c * 1e6).round() / 1e6)
                    ),
                );
            }
        }
        Ok(())
    }

    /// The scene up to its meshes' files: numbers, names, materials, room, boxes,
    /// ramps, stairs, mesh entries, friction zones.
    pub(crate) fn check_geometry(&self) -> Check {
        let s = self.scene;
        if s.name.trim().is_empty() {
            self.fail("name", "expected a non-empty name")?;
        }
        self.non_negative("floor_friction", s.floor_friction)?;
        for (name, m) in &s.materials {
            let key = format!("materials.{name}.reflectivity");
            self.finite(&key, m.reflectivity)?;
            if !(0.0..=1.0).contains(&m.reflectivity) {
                self.fail(
                    &key,
                    format!("expected a value from 0 to 1, got {:?}", m.reflectivity),
                )?;
            }
        }
        self.check_room()?;
        self.check_names()?;
        self.check_boxes()?;
        self.check_ramps()?;
        self.check_stairs()?;
        self.check_mesh_entries()?;
        self.check_friction_zones()
    }

    fn check_room(&self) -> Check {
        let room = &self.scene.room;
        self.finite_all("room.min_m", &room.min_m)?;
        self.finite_all("room.max_m", &room.max_m)?;
        if (0..3).any(|k| room.max_m[k] <= room.min_m[k]) {
            self.fail(
                "room.max_m",
                format!(
                    "expected every component > room.min_m {:?}, got {:?}",
                    room.min_m, room.max_m
                ),
            )?;
        }
        self.finite_all("room.floor_tilt_mrad", &room.floor_tilt_mrad)?;
        if room
            .floor_tilt_mrad
            .iter()
            .any(|t| t.abs() > MAX_FLOOR_TILT_MRAD)
        {
            self.fail(
                "room.floor_tilt_mrad",
                format!(
                    "expected each component within ±{MAX_FLOOR_TILT_MRAD} mrad, got {:?}",
                    room.floor_tilt_mrad
                ),
            )?;
        }
        let [lo, hi] = [room.min_m, room.max_m];
        let highest_m = [
            [lo[0], lo[1]],
            [hi[0], lo[1]],
            [hi[0], hi[1]],
            [lo[0], hi[1]],
        ]
        .iter()
        .map(|c| room.floor_z_at(c[0], c[1]))
        .fold(f64::NEG_INFINITY, f64::max);
        if highest_m >= 0.5 * (lo[2] + hi[2]) {
            self.fail(
                "room.floor_tilt_mrad",
                format!(
                    "expected the floor to rise less than half the room's height, but it reaches z = {highest_m:.3} m"
                ),
            )?;
        }
        self.material("room.material", &room.material)
    }

    fn check_names(&self) -> Check {
        let s = self.scene;
        let names = s
            .boxes
            .iter()
            .enumerate()
            .map(|(i, b)| (format!("box[{i}].name"), &b.name))
            .chain(
                s.ramps
                    .iter()
                    .enumerate()
                    .map(|(i, r)| (format!("ramp[{i}].name"), &r.name)),
            )
            .chain(
                s.stairs
                    .iter()
                    .enumerate()
                    .map(|(i, st)| (format!("stairs[{i}].name"), &st.name)),
            )
            .chain(
                s.meshes
                    .iter()
                    .enumerate()
                    .map(|(i, m)| (format!("mesh[{i}].name"), &m.name)),
            );
        let mut seen: BTreeMap<&str, String> = BTreeMap::new();
        for (key, name) in names {
            if name.trim().is_empty() {
                self.fail(&key, "expected a non-empty name")?;
            }
            if name == "room" {
                self.fail(&key, "expected a name other than `room` (the room's solid)")?;
            }
            if let Some(first) = seen.get(name.as_str()) {
                self.fail(
                    &key,
                    format!("duplicate name `{name}`, already used by `{first}`"),
                )?;
            }
            seen.insert(name, key);
        }
        Ok(())
    }

    fn check_boxes(&self) -> Check {
        for (i, b) in self.scene.boxes.iter().enumerate() {
            let key = |field: &str| format!("box[{i}].{field}");
            self.finite_all(&key("center_m"), &b.center_m)?;
            self.positive_all(&key("size_m"), &b.size_m)?;
            self.finite(&key("yaw_deg"), b.yaw_deg)?;
            self.material(&key("material"), &b.material)?;
            for (j, face) in b.truth_faces.iter().enumerate() {
                if b.truth_faces[..j].contains(face) {
                    self.fail(
                        format!("box[{i}].truth_faces[{j}]"),
                        format!("duplicate face `{}`", face.name()),
                    )?;
                }
            }
            let world_from_box = b.world_from_box();
            let h = b.half_extents_m();
            let corners: Vec<[f64; 3]> = corner_signs()
                .map(|s| {
                    let p = world_from_box * Point3::new(s[0] * h[0], s[1] * h[1], s[2] * h[2]);
                    [p.x, p.y, p.z]
                })
                .collect();
            self.inside_room(&key("center_m"), &format!("box `{}`", b.name), &corners)?;
        }
        Ok(())
    }

    fn check_ramps(&self) -> Check {
        let floor_z_m = self.scene.room.min_m[2];
        for (i, r) in self.scene.ramps.iter().enumerate() {
            let key = |field: &str| format!("ramp[{i}].{field}");
            self.finite_all(&key("start_m"), &r.start_m)?;
            self.finite(&key("yaw_deg"), r.yaw_deg)?;
            self.positive(&key("length_m"), r.length_m)?;
            self.positive(&key("width_m"), r.width_m)?;
            self.positive(&key("rise_m"), r.rise_m)?;
            self.non_negative(&key("landing_m"), r.landing_m)?;
            self.non_negative(&key("descent_m"), r.descent_m)?;
            self.material(&key("material"), &r.material)?;
            let (vertices, _) = r.wedge(floor_z_m);
            self.inside_room(&key("start_m"), &format!("ramp `{}`", r.name), &vertices)?;
        }
        Ok(())
    }

    fn check_stairs(&self) -> Check {
        let floor_z_m = self.scene.room.min_m[2];
        for (i, st) in self.scene.stairs.iter().enumerate() {
            let key = |field: &str| format!("stairs[{i}].{field}");
            self.finite_all(&key("start_m"), &st.start_m)?;
            self.finite(&key("yaw_deg"), st.yaw_deg)?;
            if st.steps == 0 {
                self.fail(key("steps"), "expected at least 1 step, got 0")?;
            }
            self.positive(&key("tread_m"), st.tread_m)?;
            self.positive(&key("riser_m"), st.riser_m)?;
            self.positive(&key("width_m"), st.width_m)?;
            self.material(&key("material"), &st.material)?;
            let mut corners = Vec::new();
            for (world_from_step, h) in st.step_blocks(floor_z_m) {
                corners.extend(corner_signs().map(|s| {
                    let p = world_from_step * Point3::new(s[0] * h[0], s[1] * h[1], s[2] * h[2]);
                    [p.x, p.y, p.z]
                }));
            }
            self.inside_room(&key("start_m"), &format!("stairs `{}`", st.name), &corners)?;
        }
        Ok(())
    }

    fn check_mesh_entries(&self) -> Check {
        for (i, m) in self.scene.meshes.iter().enumerate() {
            let key = |field: &str| format!("mesh[{i}].{field}");
            if crate::mesh::MeshFormat::of_path(&m.path).is_none() {
                self.fail(
                    key("path"),
                    format!(
                        "expected a file ending in .obj, .stl or .ply, got `{}`",
                        m.path
                    ),
                )?;
            }
            self.finite_all(&key("position_m"), &m.position_m)?;
            self.finite(&key("yaw_deg"), m.yaw_deg)?;
            self.positive(&key("scale"), m.scale)?;
            self.material(&key("material"), &m.material)?;
        }
        Ok(())
    }

    /// The loaded meshes lie inside the room.
    pub(crate) fn check_mesh_placement(&self) -> Check {
        for (i, (m, geometry)) in self
            .scene
            .meshes
            .iter()
            .zip(&self.scene.mesh_geometry)
            .enumerate()
        {
            if let Some((lo, hi)) = geometry.bounds() {
                self.inside_room(
                    &format!("mesh[{i}].position_m"),
                    &format!("mesh `{}` (scaled and placed)", m.name),
                    &[lo, hi],
                )?;
            }
        }
        Ok(())
    }

    fn check_friction_zones(&self) -> Check {
        for (i, z) in self.scene.friction_zones.iter().enumerate() {
            let key = |field: &str| format!("friction_zone[{i}].{field}");
            self.finite_all(&key("min_m"), &z.min_m)?;
            self.finite_all(&key("max_m"), &z.max_m)?;
            if (0..2).any(|k| z.max_m[k] <= z.min_m[k]) {
                self.fail(
                    key("max_m"),
                    format!(
                        "expected every component > min_m {:?}, got {:?}",
                        z.min_m, z.max_m
                    ),
                )?;
            }
            self.non_negative(&key("friction"), z.friction)?;
        }
        Ok(())
    }

    /// The robot: start pose and plan segments, then the start and the whole planned
    /// path inside the room and clear of blocking solids. Needs the meshes loaded.
    pub(crate) fn check_robot(&self) -> Check {
        let robot = &self.scene.robot;
        self.finite("robot.start.x_m", robot.start.x_m)?;
        self.finite("robot.start.y_m", robot.start.y_m)?;
        self.finite("robot.start.yaw_deg", robot.start.yaw_deg)?;
        if robot.plan.is_empty() {
            self.fail("robot.plan", "expected at least one segment, got none")?;
        }
        for (i, segment) in robot.plan.iter().enumerate() {
            self.check_segment(i, segment)?;
        }
        let obstacles = self.obstacles();
        let start = [robot.start.x_m, robot.start.y_m];
        if let Some(problem) = self.blocked(&obstacles, start) {
            self.fail(
                "robot.start",
                format!("expected a free spot on the floor, but {problem}"),
            )?;
        }
        for leg in robot.trajectory().legs() {
            let turn_rad = (leg.twist.omega_rad_s * leg.duration_s).abs();
            let samples = (leg.length_m() / PATH_STEP_M)
                .max(turn_rad / PATH_STEP_RAD)
                .ceil()
                .max(1.0);
            // a whole number ≥ 1, small: plans are metres long
            let samples = samples.min(1e7) as u32;
            for k in 1..=samples {
                let pose = leg.pose_after(leg.duration_s * f64::from(k) / f64::from(samples));
                if let Some(problem) = self.blocked(&obstacles, [pose.x_m, pose.y_m]) {
                    self.fail(
                        format!("robot.plan[{}]", leg.segment),
                        format!(
                            "the planned path ({}) is blocked: {problem}",
                            robot.plan[leg.segment].kind()
                        ),
                    )?;
                }
            }
        }
        Ok(())
    }

    fn check_segment(&self, i: usize, segment: &PlanSegment) -> Check {
        let key = |field: &str| format!("robot.plan[{i}].{field}");
        match segment {
            PlanSegment::Straight {
                distance_m,
                speed_mps,
            } => {
                self.non_zero(&key("distance_m"), *distance_m)?;
                self.positive(&key("speed_mps"), *speed_mps)
            }
            PlanSegment::Turn {
                angle_deg,
                rate_dps,
            } => {
                self.non_zero(&key("angle_deg"), *angle_deg)?;
                self.positive(&key("rate_dps"), *rate_dps)
            }
            PlanSegment::Arc {
                radius_m,
                angle_deg,
                speed_mps,
            } => {
                self.positive(&key("radius_m"), *radius_m)?;
                self.non_zero(&key("angle_deg"), *angle_deg)?;
                self.positive(&key("speed_mps"), *speed_mps)
            }
            PlanSegment::Circle {
                radius_m,
                speed_mps,
                turns,
                direction: _,
            } => {
                self.positive(&key("radius_m"), *radius_m)?;
                self.positive(&key("speed_mps"), *speed_mps)?;
                self.positive(&key("turns"), *turns)
            }
            PlanSegment::Waypoints {
                points_m,
                speed_mps,
                rate_dps,
            } => {
                if points_m.is_empty() {
                    self.fail(key("points_m"), "expected at least one point, got none")?;
                }
                for (j, p) in points_m.iter().enumerate() {
                    self.finite_all(&format!("robot.plan[{i}].points_m[{j}]"), p)?;
                }
                self.positive(&key("speed_mps"), *speed_mps)?;
                self.positive(&key("rate_dps"), *rate_dps)
            }
            PlanSegment::Wait { duration_s } => self.positive(&key("duration_s"), *duration_s),
        }
    }

    /// The footprints of the solids that block the robot.
    fn obstacles(&self) -> Vec<Obstacle> {
        let s = self.scene;
        let blocking_z_m = s.room.min_m[2] + BLOCKING_HEIGHT_M;
        let mut obstacles = Vec::new();
        for b in &s.boxes {
            if b.center_m[2] - b.size_m[2] / 2.0 < blocking_z_m {
                obstacles.push(Obstacle {
                    what: format!("box `{}`", b.name),
                    world_from_footprint: b.world_from_box(),
                    half_m: [b.size_m[0] / 2.0, b.size_m[1] / 2.0],
                });
            }
        }
        for st in &s.stairs {
            let (ahead, _) = ahead_and_left(st.yaw_deg);
            let half_length_m = f64::from(st.steps) * st.tread_m / 2.0;
            let center = Vector3::new(
                st.start_m[0] + half_length_m * ahead[0],
                st.start_m[1] + half_length_m * ahead[1],
                0.0,
            );
            obstacles.push(Obstacle {
                what: format!("stairs `{}`", st.name),
                world_from_footprint: Isometry3::new(
                    center,
                    Vector3::z() * st.yaw_deg.to_radians(),
                ),
                half_m: [half_length_m, st.width_m / 2.0],
            });
        }
        for (m, geometry) in s.meshes.iter().zip(&s.mesh_geometry) {
            if let Some((lo, hi)) = geometry.bounds()
                && lo[2] < blocking_z_m
            {
                let center = Vector3::new((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, 0.0);
                obstacles.push(Obstacle {
                    what: format!("mesh `{}` (its bounding box)", m.name),
                    world_from_footprint: Isometry3::translation(center.x, center.y, 0.0),
                    half_m: [(hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0],
                });
            }
        }
        obstacles
    }

    /// Why the robot's centre cannot be at `p`, if it cannot.
    fn blocked(&self, obstacles: &[Obstacle], p: [f64; 2]) -> Option<String> {
        let (lo, hi) = (self.scene.room.min_m, self.scene.room.max_m);
        if !(p[0] > lo[0] && p[0] < hi[0] && p[1] > lo[1] && p[1] < hi[1]) {
            return Some(format!(
                "({:.3}, {:.3}) is outside the room's floor {:?}–{:?}",
                p[0],
                p[1],
                [lo[0], lo[1]],
                [hi[0], hi[1]]
            ));
        }
        obstacles
            .iter()
            .find(|o| o.contains(p))
            .map(|o| format!("({:.3}, {:.3}) is inside {}", p[0], p[1], o.what))
    }
}

/// A blocking solid's footprint on the floor: a rectangle.
struct Obstacle {
    what: String,
    world_from_footprint: Isometry3<f64>,
    half_m: [f64; 2],
}

impl Obstacle {
    /// Strictly inside: the robot may touch an edge.
    fn contains(&self, p: [f64; 2]) -> bool {
        let local = self
            .world_from_footprint
            .inverse_transform_point(&Point3::new(
                p[0],
                p[1],
                self.world_from_footprint.translation.z,
            ));
        local.x.abs() < self.half_m[0] && local.y.abs() < self.half_m[1]
    }
}

fn corner_signs() -> impl Iterator<Item = [f64; 3]> {
    (0..8).map(|c| {
        let sign = |bit: u32| if c & (1 << bit) == 0 { -1.0 } else { 1.0 };
        [sign(0), sign(1), sign(2)]
    })
}
