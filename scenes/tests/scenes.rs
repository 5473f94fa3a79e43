//! The example and the built-in scenes load, and their solids, truth and plans are
//! what their files say.

// Test helpers outside #[test] functions panic on purpose too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::f64::consts::{PI, TAU};

use nalgebra::{Point3, Vector3};
use scantwin_core::frames::wrap_angle;
use scantwin_scenes::{PlanSegment, Scene, Shape, Solid, builtin, builtin_names};

const EXAMPLE: &str = include_str!("../builtin/example.toml");

fn load(name: &str) -> Scene {
    builtin(name)
        .unwrap_or_else(|| panic!("no built-in `{name}`"))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn dimension(scene: &Scene, name: &str) -> f64 {
    scene
        .truth_dimensions()
        .into_iter()
        .find(|d| d.name == name)
        .unwrap()
        .distance_m
}

#[test]
fn the_example_loads_as_written() {
    let scene = Scene::from_toml_str(EXAMPLE, "example.toml", None).unwrap();
    assert_eq!(scene.name, "example");
    let solids = scene.solids();
    assert_eq!(solids.len(), 2);
    assert_eq!(
        solids[0],
        Solid {
            name: "room".into(),
            shape: Shape::Room {
                min_m: [-1.0, -2.0, 0.0],
                max_m: [7.0, 2.5, 2.6]
            },
            reflectivity: 0.85,
        }
    );
    match &solids[1].shape {
        Shape::Cuboid {
            world_from_box,
            half_extents_m,
        } => {
            assert_eq!(*half_extents_m, [0.6, 0.25, 0.6]);
            assert_eq!(
                world_from_box.translation.vector,
                Vector3::new(3.0, 2.1, 0.6)
            );
        }
        other => panic!("cabinet is {other:?}"),
    }
    assert_eq!(solids[1].reflectivity, 0.5);
    let names: Vec<_> = scene.truth_planes().into_iter().map(|p| p.name).collect();
    assert_eq!(
        names,
        [
            "floor",
            "ceiling",
            "wall_x_min",
            "wall_x_max",
            "wall_y_min",
            "wall_y_max"
        ]
    );
    assert_eq!(dimension(&scene, "L1"), 8.0);
    assert_eq!(dimension(&scene, "L2"), 4.5);
    assert_eq!(dimension(&scene, "L3"), 2.6);
    assert_eq!(scene.robot.plan.len(), 3);
    assert!(matches!(scene.robot.plan[2], PlanSegment::Arc { .. }));
}

#[test]
fn friction_zones_override_the_floor_inside_them_only() {
    let scene = Scene::from_toml_str(EXAMPLE, "example.toml", None).unwrap();
    assert_eq!(scene.friction_at(5.0, 0.0), 0.2);
    assert_eq!(
        scene.friction_at(4.0, -1.0),
        0.2,
        "edges belong to the zone"
    );
    assert_eq!(scene.friction_at(3.9, 0.0), 0.8);
    assert_eq!(scene.friction_at(0.0, 0.0), scene.floor_friction);
}

#[test]
fn every_builtin_loads_validates_and_describes_itself() {
    let names = builtin_names();
    for required in ["lab", "calibration", "stairwell", "corridor"] {
        assert!(names.contains(&required), "missing built-in `{required}`");
    }
    for name in names {
        let scene = load(name);
        assert_eq!(scene.name, name);
        if name != "example" {
            assert!(!scene.description.is_empty(), "{name} has no description");
        }
        let solids = scene.solids();
        assert!(matches!(solids[0].shape, Shape::Room { .. }));
        assert!(solids.iter().all(|s| (0.0..=1.0).contains(&s.reflectivity)));
        let planes = scene.truth_planes();
        for p in &planes {
            let n = Vector3::from(p.normal);
            assert!(
                (n.norm() - 1.0).abs() < 1e-12,
                "{name}: {} not unit",
                p.name
            );
        }
        // every plane has a unique name
        let mut plane_names: Vec<_> = planes.iter().map(|p| p.name.as_str()).collect();
        plane_names.sort_unstable();
        plane_names.dedup();
        assert_eq!(plane_names.len(), planes.len());
        // and what a scene serializes to loads again to the same scene
        let text = toml::to_string(&scene).unwrap();
        let again = Scene::from_toml_str(&text, name, None).unwrap();
        assert_eq!(again, scene, "{name} does not survive a TOML round trip");
    }
}

#[test]
fn resolve_finds_builtins_and_files() {
    assert_eq!(Scene::resolve("lab").unwrap().name, "lab");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    std::fs::write(&path, EXAMPLE).unwrap();
    assert_eq!(
        Scene::resolve(path.to_str().unwrap()).unwrap().name,
        "example"
    );
}

#[test]
fn lab_is_the_papers_room_driven_in_a_closed_loop_at_20_cm_per_s() {
    let scene = load("lab");
    assert_eq!(dimension(&scene, "L1"), 10.33);
    assert_eq!(dimension(&scene, "L2"), 5.85);
    assert_eq!(dimension(&scene, "L3"), 2.35);
    assert!(scene.boxes.iter().any(|b| b.name.starts_with("worktop")));
    assert!(scene.boxes.iter().any(|b| b.name.starts_with("cabinet")));
    for segment in &scene.robot.plan {
        match segment {
            PlanSegment::Straight { speed_mps, .. } => assert_eq!(*speed_mps, 0.2),
            PlanSegment::Turn { angle_deg, .. } => assert_eq!(*angle_deg, 90.0),
            other => panic!("unexpected {other:?}"),
        }
    }
    let trajectory = scene.robot.trajectory();
    let (start, end) = (scene.robot.start.to_pose(), trajectory.end_pose());
    assert!((end.x_m - start.x_m).abs() < 1e-9 && (end.y_m - start.y_m).abs() < 1e-9);
    assert!(wrap_angle(end.yaw_rad - start.yaw_rad).abs() < 1e-9);
    assert!((trajectory.length_m() - 21.9).abs() < 1e-9);
    assert!((trajectory.duration_s() - 121.5).abs() < 1e-9);
    // the loop keeps ~1 m from every wall (the lidar sees them all within 10 m)
    let (lo, hi) = (scene.room.min_m, scene.room.max_m);
    for k in 0..=1000 {
        let p = trajectory.pose_at(trajectory.duration_s() * f64::from(k) / 1000.0);
        let nearest = (p.x_m - lo[0])
            .min(hi[0] - p.x_m)
            .min(p.y_m - lo[1])
            .min(hi[1] - p.y_m);
        assert!(
            (1.0..1.5).contains(&nearest),
            "{p:?} is {nearest} m from a wall"
        );
    }
}

#[test]
fn calibration_drives_a_circle_of_83_cm_then_turns_in_place_in_view_of_the_room() {
    let scene = load("calibration");
    // The circle, then two turns in place (the odometry calibration's second
    // wheel-speed ratio).
    assert!(matches!(
        scene.robot.plan.as_slice(),
        [
            PlanSegment::Circle { radius_m, turns, .. },
            PlanSegment::Turn { angle_deg, .. },
        ] if *radius_m == 0.83 && *turns == 1.0 && *angle_deg == 720.0
    ));
    let trajectory = scene.robot.trajectory();
    assert!((trajectory.length_m() - TAU * 0.83).abs() < 1e-9);
    let twist = trajectory.twist_at(1.0);
    assert!((twist.v_mps - 0.2).abs() < 1e-12);
    let planes = scene.truth_planes();
    let board = planes
        .iter()
        .find(|p| p.name == "target_board_y_min")
        .unwrap();
    assert_eq!(board.normal, [0.0, -1.0, 0.0]);
    assert!((board.offset_m + 4.71).abs() < 1e-12);
    // walls, ceiling and board are between 0.3 m and 10 m from every pose of the circle
    for k in 0..360 {
        let p = trajectory.pose_at(trajectory.duration_s() * f64::from(k) / 360.0);
        for plane in planes.iter().filter(|p| p.name != "floor") {
            let n = Vector3::from(plane.normal);
            for z_m in [0.2, 0.3] {
                let d = (n.dot(&Vector3::new(p.x_m, p.y_m, z_m)) - plane.offset_m).abs();
                assert!(
                    (0.3..10.0).contains(&d),
                    "{} is {d} m from {p:?}",
                    plane.name
                );
            }
        }
    }
    let end = trajectory.end_pose();
    assert!((end.x_m - 3.0).abs() < 1e-9 && (end.y_m - 1.67).abs() < 1e-9);
}

#[test]
fn stairwell_has_stairs_a_landing_a_beam_and_a_mesh_column() {
    let scene = load("stairwell");
    let solids = scene.solids();
    let steps: Vec<_> = solids
        .iter()
        .filter(|s| s.name.starts_with("flight["))
        .collect();
    assert_eq!(steps.len(), 10);
    match &steps[9].shape {
        Shape::Cuboid {
            world_from_box,
            half_extents_m,
        } => {
            let top = world_from_box.translation.z + half_extents_m[2];
            assert!((top - 1.8).abs() < 1e-12, "last step tops at {top}");
        }
        other => panic!("a step is {other:?}"),
    }
    assert!(solids.iter().any(|s| s.name == "landing"));
    assert!(solids.iter().any(|s| s.name == "beam"));
    let column = solids.iter().find(|s| s.name == "column").unwrap();
    match &column.shape {
        Shape::TriMesh {
            vertices_m,
            triangles,
        } => {
            assert_eq!(vertices_m.len(), 16);
            assert_eq!(triangles.len(), 8 * 2 + 6 * 2);
            for v in vertices_m {
                let r = (v[0] - 6.5).hypot(v[1] - 0.4);
                assert!(
                    (r - 0.15).abs() < 1e-6 && (v[2] == 0.0 || v[2] == 5.0),
                    "{v:?}"
                );
            }
            assert!(
                signed_volume(vertices_m, triangles) > 0.0,
                "column faces inward"
            );
        }
        other => panic!("column is {other:?}"),
    }
}

#[test]
fn corridor_is_at_least_50_m_and_driven_straight() {
    let scene = load("corridor");
    assert!(dimension(&scene, "L1") >= 50.0);
    assert!(matches!(
        scene.robot.plan.as_slice(),
        [PlanSegment::Straight { distance_m, .. }] if *distance_m >= 50.0
    ));
}

/// Volume enclosed by a closed triangle mesh, positive when it is wound outward.
fn signed_volume(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| Vector3::from(vertices[i as usize]));
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

const RAMP_SCENE: &str = r#"
name = "ramp"
[materials]
concrete = { reflectivity = 0.7 }
[room]
min_m = [0.0, 0.0, 0.0]
max_m = [10.0, 6.0, 3.0]
material = "concrete"
[[ramp]]
name = "ramp"
start_m = [2.0, 3.0]
yaw_deg = 30.0
length_m = 3.0
width_m = 1.2
rise_m = 0.25
material = "concrete"
[robot]
start = { x_m = 1.0, y_m = 1.0, yaw_deg = 0.0 }
plan = [{ kind = "wait", duration_s = 1.0 }]
"#;

#[test]
fn a_ramp_is_an_outward_wedge_whose_top_is_its_truth_plane() {
    let scene = Scene::from_toml_str(RAMP_SCENE, "ramp.toml", None).unwrap();
    let solids = scene.solids();
    let Shape::TriMesh {
        vertices_m,
        triangles,
    } = &solids[1].shape
    else {
        panic!("the ramp is {:?}", solids[1].shape);
    };
    assert_eq!((vertices_m.len(), triangles.len()), (6, 8));
    let volume = signed_volume(vertices_m, triangles);
    assert!(
        (volume - 3.0 * 1.2 * 0.25 / 2.0).abs() < 1e-12,
        "volume {volume}"
    );
    let plane = scene
        .truth_planes()
        .into_iter()
        .find(|p| p.name == "ramp_surface")
        .unwrap();
    let n = Vector3::from(plane.normal);
    // the foot edge and the high edge lie on the plane
    for i in [0, 1, 2, 3] {
        let d = n.dot(&Vector3::from(vertices_m[i])) - plane.offset_m;
        assert!(d.abs() < 1e-12, "vertex {i} is {d} m off the surface");
    }
    // the normal leans back against the ascent (30°) by atan(rise / length)
    let tilt = n.z.acos();
    assert!((tilt - (0.25f64 / 3.0).atan()).abs() < 1e-12);
    assert!((n.y.atan2(n.x) - (30f64.to_radians() - PI)).abs() < 1e-12);
    // the top edge is rise_m above the floor, length_m along 30°
    let high = Point3::from(vertices_m[3]);
    assert!((high.z - 0.25).abs() < 1e-12);
}

const MESH_SCENE: &str = r#"
name = "meshes"
[materials]
plaster = { reflectivity = 0.8 }
[room]
min_m = [0.0, 0.0, 0.0]
max_m = [10.0, 10.0, 3.0]
material = "plaster"
[[mesh]]
name = "obj_tetra"
path = "parts/tetra.obj"
position_m = [2.0, 3.0, 0.0]
yaw_deg = 90.0
scale = 2.0
material = "plaster"
[[mesh]]
name = "stl_tetra"
path = "tetra.stl"
position_m = [6.0, 6.0, 0.5]
material = "plaster"
[[mesh]]
name = "ascii_stl"
path = "ascii.STL"
position_m = [8.0, 2.0, 0.0]
material = "plaster"
[robot]
start = { x_m = 5.0, y_m = 1.0, yaw_deg = 0.0 }
plan = [{ kind = "straight", distance_m = 1.0, speed_mps = 0.2 }]
"#;

const TETRA: [[f32; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];
/// Outward (counter-clockwise from outside).
const TETRA_FACES: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

#[test]
fn obj_and_stl_meshes_load_relative_to_the_scene_file_scaled_turned_and_placed() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("parts")).unwrap();
    let mut obj = String::from("# a tetrahedron\no tetra\n");
    for v in TETRA {
        obj.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
    }
    for f in TETRA_FACES {
        obj.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
    }
    std::fs::write(dir.path().join("parts/tetra.obj"), obj).unwrap();

    let triangles: Vec<stl_io::Triangle> = TETRA_FACES
        .iter()
        .map(|f| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0, 0.0, 0.0]),
            vertices: f.map(|i| stl_io::Vertex::new(TETRA[i])),
        })
        .collect();
    let mut stl = std::fs::File::create(dir.path().join("tetra.stl")).unwrap();
    stl_io::write_stl(&mut stl, triangles.iter()).unwrap();
    drop(stl);
    let mut ascii = String::from("solid tetra\n");
    for f in TETRA_FACES {
        ascii.push_str("facet normal 0 0 0\nouter loop\n");
        for i in f {
            let v = TETRA[i];
            ascii.push_str(&format!("vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        ascii.push_str("endloop\nendfacet\n");
    }
    ascii.push_str("endsolid tetra\n");
    std::fs::write(dir.path().join("ascii.STL"), ascii).unwrap();

    let scene_path = dir.path().join("meshes.toml");
    std::fs::write(&scene_path, MESH_SCENE).unwrap();
    let scene = Scene::load(&scene_path).unwrap_or_else(|e| panic!("{e}"));
    let solids = scene.solids();
    assert_eq!(solids.len(), 4);
    let mesh = |name: &str| match &solids.iter().find(|s| s.name == name).unwrap().shape {
        Shape::TriMesh {
            vertices_m,
            triangles,
        } => (vertices_m.clone(), triangles.clone()),
        other => panic!("{name} is {other:?}"),
    };

    let (vertices, triangles) = mesh("obj_tetra");
    assert_eq!((vertices.len(), triangles.len()), (4, 4));
    // scaled by 2, turned 90° left, moved to (2, 3, 0): file x → world y
    let expected = [
        [2.0, 3.0, 0.0],
        [2.0, 5.0, 0.0],
        [0.0, 3.0, 0.0],
        [2.0, 3.0, 2.0],
    ];
    // (tobj numbers vertices in the order the faces first use them)
    for e in expected {
        let found = vertices
            .iter()
            .any(|v| (Vector3::from(*v) - Vector3::from(e)).norm() < 1e-12);
        assert!(found, "no vertex at {e:?} in {vertices:?}");
    }
    assert!((signed_volume(&vertices, &triangles) - 8.0 / 6.0).abs() < 1e-12);

    for name in ["stl_tetra", "ascii_stl"] {
        let (vertices, triangles) = mesh(name);
        assert_eq!((vertices.len(), triangles.len()), (4, 4), "{name}");
        assert!(
            (signed_volume(&vertices, &triangles) - 1.0 / 6.0).abs() < 1e-9,
            "{name}"
        );
    }
    let (vertices, _) = mesh("stl_tetra");
    assert!(vertices.contains(&[6.0, 6.0, 1.5]));
}

#[test]
fn the_robot_may_start_under_a_box_that_is_high_enough() {
    let high_box = format!(
        "{EXAMPLE}\n[[box]]\nname = \"shelf\"\ncenter_m = [0.0, 0.0, 2.0]\n\
         size_m = [1.0, 1.0, 0.2]\nmaterial = \"wood\"\n"
    );
    Scene::from_toml_str(&high_box, "x.toml", None).unwrap();
}

#[test]
fn integers_are_accepted_where_numbers_are_expected() {
    let text = EXAMPLE
        .replace("distance_m = 5.0", "distance_m = 5")
        .replace("max_m = [7.0, 2.5, 2.6]", "max_m = [7, 2.5, 2.6]");
    let scene = Scene::from_toml_str(&text, "ints.toml", None).unwrap();
    assert_eq!(scene.room.max_m[0], 7.0);
    assert!(matches!(
        scene.robot.plan[0],
        PlanSegment::Straight { distance_m, .. } if distance_m == 5.0
    ));
}

#[test]
fn the_last_friction_zone_containing_a_point_wins() {
    let text = format!(
        "{EXAMPLE}\n[[friction_zone]]\nmin_m = [5.0, -0.5]\nmax_m = [5.5, 0.5]\nfriction = 0.05\n"
    );
    let scene = Scene::from_toml_str(&text, "zones.toml", None).unwrap();
    assert_eq!(scene.friction_at(5.2, 0.0), 0.05);
    assert_eq!(scene.friction_at(4.5, 0.0), 0.2);
}
