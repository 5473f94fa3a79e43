//! URDF → the keys a URDF can say: the wheels (radius, separation), the lidar's and the
//! IMU's poses.
//!
//! The wheels are the two `continuous` joints whose child link has a `cylinder`
//! collision; their radius is the cylinder's, their separation the distance between the
//! two wheel centres across the base. The project's base frame is the centre of motion
//! on the floor: the axle midpoint, one wheel radius down, with the axes of the URDF's
//! `base_footprint` (or `base_link`), x forward and z up. Every link is posed through the
//! joint chain from the tree's root. The lidar link is a `LaserScan` frame (REP 103),
//! converted to the lidar frame by [`LidarMount::from_laser_scan_pose`], the one place
//! that conversion lives.

use std::collections::HashMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use roxmltree::{Document, Node};
use scantwin_core::frames::LidarMount;

use super::schema::{MAX_MOUNT_RAD, Value};
use super::{Entry, RobotError, Source};

/// The lidar links looked for, in this order, when none is named.
pub const DEFAULT_LIDAR_LINKS: &[&str] = &["laser", "base_scan", "lidar", "laser_frame"];
/// The IMU links looked for, in this order (the IMU is optional in a URDF).
pub const DEFAULT_IMU_LINKS: &[&str] = &["imu_link", "imu"];
/// The base links, in this order.
const BASE_LINKS: &[&str] = &["base_footprint", "base_link"];

/// A joint as read.
#[derive(Debug)]
struct Joint<'a> {
    name: &'a str,
    kind: &'a str,
    parent: &'a str,
    child: &'a str,
    parent_from_child: Isometry3<f64>,
    axis: Vector3<f64>,
    line: usize,
}

struct Reader<'a, 'input> {
    document: &'a Document<'input>,
    origin: &'a str,
}

impl<'a, 'input> Reader<'a, 'input> {
    fn line(&self, node: Node) -> usize {
        self.document.text_pos_at(node.range().start).row as usize
    }

    fn error(&self, node: Option<Node>, what: String, message: impl Into<String>) -> RobotError {
        RobotError::invalid(self.origin, node.map(|n| self.line(n)), Some(what), message)
    }

    /// Numbers of an attribute (`xyz="0 0.1 0.2"`), `n` of them, each finite.
    fn numbers(
        &self,
        node: Node,
        attribute: &str,
        n: usize,
        what: &str,
    ) -> Result<Option<Vec<f64>>, RobotError> {
        let Some(text) = node.attribute(attribute) else {
            return Ok(None);
        };
        let values: Option<Vec<f64>> = text
            .split_whitespace()
            .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect();
        match values {
            Some(v) if v.len() == n => Ok(Some(v)),
            _ => Err(self.error(
                Some(node),
                format!("{what} <{}> {attribute}", node.tag_name().name()),
                format!("expected {n} finite numbers, got \"{text}\""),
            )),
        }
    }

    /// The pose of an `<origin xyz rpy>` child (identity without one).
    fn origin_of(&self, node: Node, what: &str) -> Result<Isometry3<f64>, RobotError> {
        let Some(origin) = child(node, "origin") else {
            return Ok(Isometry3::identity());
        };
        let xyz = self
            .numbers(origin, "xyz", 3, what)?
            .unwrap_or(vec![0.0; 3]);
        let rpy = self
            .numbers(origin, "rpy", 3, what)?
            .unwrap_or(vec![0.0; 3]);
        Ok(Isometry3::from_parts(
            Translation3::new(xyz[0], xyz[1], xyz[2]),
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        ))
    }
}

fn child<'a, 'input>(node: Node<'a, 'input>, name: &str) -> Option<Node<'a, 'input>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == name)
}

/// The keys a URDF gives, each with the elements it came from.
pub(crate) fn read(
    text: &str,
    origin: &str,
    lidar_link: Option<&str>,
) -> Result<Vec<Entry>, RobotError> {
    let document = Document::parse(text).map_err(|e| {
        RobotError::invalid(
            origin,
            Some(e.pos().row as usize),
            None,
            format!("not a URDF: not XML: {e}"),
        )
    })?;
    let reader = Reader {
        document: &document,
        origin,
    };
    let root = document.root_element();
    if root.tag_name().name() != "robot" {
        return Err(reader.error(
            Some(root),
            format!("<{}>", root.tag_name().name()),
            "not a URDF: expected a <robot> root element",
        ));
    }
    let mut links: HashMap<&str, Node> = HashMap::new();
    for link in root
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "link")
    {
        let Some(name) = link.attribute("name") else {
            return Err(reader.error(Some(link), "<link>".to_owned(), "expected a name"));
        };
        links.insert(name, link);
    }
    let mut joints = Vec::new();
    for joint in root
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "joint")
    {
        let name = joint.attribute("name").unwrap_or("");
        let what = format!("joint \"{name}\"");
        let link_of = |tag: &str| -> Result<&str, RobotError> {
            let link = child(joint, tag).and_then(|n| n.attribute("link"));
            match link {
                Some(l) if links.contains_key(l) => Ok(l),
                Some(l) => Err(reader.error(
                    Some(joint),
                    what.clone(),
                    format!("its {tag} link \"{l}\" is not a link of this URDF"),
                )),
                None => Err(reader.error(
                    Some(joint),
                    what.clone(),
                    format!("expected a <{tag} link=\"…\"/>"),
                )),
            }
        };
        let axis = match child(joint, "axis") {
            Some(axis) => reader
                .numbers(axis, "xyz", 3, &what)?
                .unwrap_or(vec![1.0, 0.0, 0.0]),
            None => vec![1.0, 0.0, 0.0],
        };
        joints.push(Joint {
            name,
            kind: joint.attribute("type").unwrap_or(""),
            parent: link_of("parent")?,
            child: link_of("child")?,
            parent_from_child: reader.origin_of(joint, &what)?,
            axis: Vector3::new(axis[0], axis[1], axis[2]),
            line: reader.line(joint),
        });
    }
    let poses = pose_tree(&reader, root, &links, &joints)?;
    let Some(base) = BASE_LINKS.iter().find(|b| links.contains_key(*b)) else {
        return Err(reader.error(
            Some(root),
            "<robot>".to_owned(),
            format!(
                "no base link (expected a link named {})",
                BASE_LINKS.join(" or ")
            ),
        ));
    };
    let root_from_base = poses[*base].0;
    let urdf_base_from = |link: &str| root_from_base.inverse() * poses[link].0;
    let via = |link: &str| poses[link].1.clone();

    // The wheels.
    let mut wheels = Vec::new();
    for joint in joints.iter().filter(|j| j.kind == "continuous") {
        let link = links[joint.child];
        let Some(collision) = child(link, "collision") else {
            continue;
        };
        let Some(cylinder) = child(collision, "geometry").and_then(|g| child(g, "cylinder")) else {
            continue;
        };
        let what = format!("link \"{}\" collision cylinder", joint.child);
        let radius = reader
            .numbers(cylinder, "radius", 1, &what)?
            .map(|v| v[0])
            .filter(|r| *r > 0.0)
            .ok_or_else(|| reader.error(Some(cylinder), what.clone(), "expected a radius > 0"))?;
        let centre = urdf_base_from(joint.child) * reader.origin_of(collision, &what)?;
        let axis = urdf_base_from(joint.child).rotation * joint.axis.normalize();
        if axis.y.abs() < 0.99 {
            return Err(RobotError::invalid(
                origin,
                Some(joint.line),
                Some(format!("joint \"{}\"", joint.name)),
                format!(
                    "a wheel's axis must lie along the base's y, got ({:.3}, {:.3}, {:.3})",
                    axis.x, axis.y, axis.z
                ),
            ));
        }
        wheels.push((joint, radius, centre.translation.vector));
    }
    if wheels.len() != 2 {
        let names: Vec<String> = wheels
            .iter()
            .map(|(j, _, _)| format!("\"{}\"", j.name))
            .collect();
        return Err(reader.error(
            Some(root),
            "<robot>".to_owned(),
            format!(
                "expected two continuous wheel joints whose links have a cylinder collision, found {}{}",
                wheels.len(),
                if names.is_empty() { String::new() } else { format!(" ({})", names.join(", ")) }
            ),
        ));
    }
    wheels.sort_by(|a, b| b.2.y.total_cmp(&a.2.y));
    let (left, right) = (&wheels[0], &wheels[1]);
    let separation = (left.2 - right.2).xy().norm();
    let radius = (left.1 + right.1) / 2.0;
    // The project's base frame in the URDF's base: the axle midpoint on the floor.
    let mid = (left.2 + right.2) / 2.0;
    let urdf_base_from_base = Isometry3::from(Translation3::new(mid.x, mid.y, mid.z - radius));
    let base_from = |link: &str| urdf_base_from_base.inverse() * urdf_base_from(link);

    let source = |element: String| Source::Urdf {
        origin: origin.to_owned(),
        element,
    };
    let entry =
        |section: &'static str, key: &'static str, unit: &'static str, value, element| Entry {
            section,
            key,
            unit,
            value,
            source: source(element),
        };
    let wheel_source = format!(
        "links \"{}\", \"{}\" collision cylinder radius (lines {}, {})",
        left.0.child,
        right.0.child,
        reader.line(links[left.0.child]),
        reader.line(links[right.0.child])
    );
    let mut entries = vec![
        entry(
            "drive",
            "wheel_radius_m",
            "m",
            Value::Number(radius),
            wheel_source,
        ),
        entry(
            "drive",
            "wheel_separation_m",
            "m",
            Value::Number(separation),
            format!(
                "joints \"{}\", \"{}\": their wheel centres {} (lines {}, {})",
                left.0.name, right.0.name, "apart across the base", left.0.line, right.0.line
            ),
        ),
    ];
    if left.1 != right.1 {
        for (key, wheel) in [
            ("left_wheel_radius_multiplier", left),
            ("right_wheel_radius_multiplier", right),
        ] {
            entries.push(entry(
                "drive",
                key,
                "1",
                Value::Number(wheel.1 / radius),
                format!(
                    "link \"{}\" collision cylinder radius / the mean",
                    wheel.0.child
                ),
            ));
        }
    }

    // The lidar.
    let lidar = match lidar_link {
        Some(name) if links.contains_key(name) => name,
        Some(name) => {
            return Err(reader.error(
                Some(root),
                format!("link \"{name}\""),
                "no such link (the lidar link named by --lidar-link)",
            ));
        }
        None => DEFAULT_LIDAR_LINKS
            .iter()
            .copied()
            .find(|l| links.contains_key(l))
            .ok_or_else(|| {
                reader.error(
                    Some(root),
                    "<robot>".to_owned(),
                    format!(
                        "no lidar link (looked for {}; name it with --lidar-link)",
                        DEFAULT_LIDAR_LINKS.join(", ")
                    ),
                )
            })?,
    };
    let mount = LidarMount::from_laser_scan_pose(&base_from(lidar));
    let angles = mount.angles.to_array();
    if angles.iter().any(|a| a.abs() > MAX_MOUNT_RAD) {
        return Err(reader.error(
            Some(links[lidar]),
            format!("link \"{lidar}\""),
            format!(
                "not a vertical push-broom mount: as a LaserScan frame its z must point along the base's x and its x along the base's y (e.g. rpy=\"1.5708 0 1.5708\"); its mount angles would be ({:.3}, {:.3}, {:.3}) rad, beyond ±{MAX_MOUNT_RAD}",
                angles[0], angles[1], angles[2]
            ),
        ));
    }
    let lidar_source = format!("link \"{lidar}\" via {}", via(lidar));
    entries.push(entry(
        "lidar",
        "xyz_m",
        "m",
        Value::Vec3(mount.lever_arm_m),
        lidar_source.clone(),
    ));
    entries.push(entry(
        "lidar",
        "mount_rad",
        "rad",
        Value::Vec3(angles),
        lidar_source,
    ));

    // The IMU, if the URDF has one.
    if let Some(imu) = DEFAULT_IMU_LINKS
        .iter()
        .copied()
        .find(|l| links.contains_key(l))
    {
        let pose = base_from(imu);
        let (roll, pitch, yaw) = pose.rotation.euler_angles();
        let imu_source = format!("link \"{imu}\" via {}", via(imu));
        entries.push(entry(
            "imu",
            "xyz_m",
            "m",
            Value::Vec3(pose.translation.vector.into()),
            imu_source.clone(),
        ));
        entries.push(entry(
            "imu",
            "rpy_rad",
            "rad",
            Value::Vec3([roll, pitch, yaw]),
            imu_source,
        ));
    }
    Ok(entries)
}

/// Every link's pose from the tree's root and the joints it is reached through.
fn pose_tree<'a>(
    reader: &Reader,
    root: Node,
    links: &HashMap<&'a str, Node>,
    joints: &[Joint<'a>],
) -> Result<HashMap<&'a str, (Isometry3<f64>, String)>, RobotError> {
    let mut parent_joint: HashMap<&str, &Joint> = HashMap::new();
    for joint in joints {
        if parent_joint.insert(joint.child, joint).is_some() {
            return Err(RobotError::invalid(
                reader.origin,
                Some(joint.line),
                Some(format!("joint \"{}\"", joint.name)),
                format!("link \"{}\" is the child of two joints", joint.child),
            ));
        }
    }
    let mut poses = HashMap::new();
    for name in links.keys() {
        let mut pose = Isometry3::identity();
        let mut chain = Vec::new();
        let mut link = *name;
        while let Some(joint) = parent_joint.get(link) {
            if chain.len() > links.len() {
                return Err(reader.error(
                    Some(root),
                    format!("joint \"{}\"", joint.name),
                    "the joints form a loop",
                ));
            }
            pose = joint.parent_from_child * pose;
            chain.push(format!("\"{}\"", joint.name));
            link = joint.parent;
        }
        let via = if chain.is_empty() {
            "no joint".to_owned()
        } else {
            chain.reverse();
            format!("joints {}", chain.join(" → "))
        };
        poses.insert(*name, (pose, via));
    }
    // Links in two trees cannot be posed against each other.
    let roots: Vec<&str> = links
        .keys()
        .copied()
        .filter(|l| !parent_joint.contains_key(l))
        .collect();
    if roots.len() > 1 {
        let mut roots = roots;
        roots.sort_unstable();
        return Err(reader.error(
            Some(root),
            "<robot>".to_owned(),
            format!(
                "the links form {} trees (roots {}): every link must hang off one root",
                roots.len(),
                roots.join(", ")
            ),
        ));
    }
    Ok(poses)
}
