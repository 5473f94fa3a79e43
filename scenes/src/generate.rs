//! Seeded rooms nobody tuned for: `generated:N` wherever a scene is taken, and
//! `scantwin scenes generate --seed N` to write one as an ordinary scene file.
//!
//! A generated room is a box room 4–15 m long (x), 3–8 m wide (y) and 2.3–3.5 m high,
//! with 0–6 boxes of furniture standing against the walls or free inside the loop, and,
//! for about one seed in four, a floor-to-ceiling block filling the room's north-east
//! corner, which makes the floor L-shaped. The robot drives one closed loop
//! counter-clockwise at 0.20 m/s, turning in place at 30°/s, at least
//! [`CLEARANCE_M`] from the walls and every obstacle, and ends at its start pose. The
//! room's L1/L2/L3 are its full length, width and height, as for every scene.
//!
//! Each room has a calibration drive, `generated-circle:N`: the same room (the same
//! solids) with the robot on one left circle at 0.20 m/s and then two turns in place at
//! 30°/s, as the built-in `calibration-wide` drives it, so that the mount and the
//! odometry can be calibrated in the room they map. The circle is the largest, of radius
//! at most [`CALIBRATION_RADIUS_MAX_M`] (calibration-wide's), whose every point keeps
//! [`CLEARANCE_M`] from the walls and every obstacle (an obstacle inside the circle is
//! allowed), nearest the room's centre among the largest; a room where no circle of
//! [`CALIBRATION_RADIUS_MIN_M`] fits has none ([`SceneError::NoCalibrationCircle`]).
//!
//! The same seed gives the same text on every machine and version: the draws come from
//! a `ChaCha8Rng` (a stream the `rand_chacha` crate keeps stable) and the numbers are
//! rounded to millimetres before they are written.

use std::fmt::Write as _;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{Scene, SceneError};

/// The prefix of a generated scene's name: `generated:7` is the room of seed 7.
pub const GENERATED_PREFIX: &str = "generated:";

/// The prefix of a generated room's calibration drive: `generated-circle:7` is the room
/// of seed 7 driven on its calibration circle.
pub const GENERATED_CIRCLE_PREFIX: &str = "generated-circle:";

/// Least distance from the loop's centre line to a wall or an obstacle, m.
pub const CLEARANCE_M: f64 = 0.6;

/// The calibration circle's largest radius, m: the built-in `calibration-wide`'s, whose
/// circle gives the lidar's yaw to ≈ 0.3–0.6 mrad.
pub const CALIBRATION_RADIUS_MAX_M: f64 = 1.8;
/// The calibration circle's least radius, m: below it a room has no calibration drive
/// (the yaw's σ grows as the circle shrinks; the paper's circle is 0.83 m).
pub const CALIBRATION_RADIUS_MIN_M: f64 = 0.5;
/// Grid step of the circle centres searched, m.
const CIRCLE_SEARCH_STEP_M: f64 = 0.02;

/// Speed on the straights, m/s, and turn rate in place, °/s.
const SPEED_MPS: f64 = 0.2;
const TURN_RATE_DPS: f64 = 30.0;

/// Furniture depth against a wall and the loop's extra distance from the walls, m.
const WALL_BOX_DEPTH_M: (f64, f64) = (0.3, 0.8);
/// Heights of furniture: below the scan plane's view of most of the wall, m.
const BOX_HEIGHT_M: (f64, f64) = (0.4, 1.2);

/// The scene of seed `seed`, validated as any scene file is.
pub fn generated(seed: u64) -> Result<Scene, SceneError> {
    Scene::from_toml_str(
        &generate_toml(seed),
        &format!("{GENERATED_PREFIX}{seed}"),
        None,
    )
}

/// The scene file of seed `seed` (TOML in the ordinary scene format, with comments
/// saying what was drawn), for a user to read or edit.
pub fn generate_toml(seed: u64) -> String {
    Layout::draw(seed).to_toml(seed)
}

/// The calibration drive of the room of seed `seed` (`generated-circle:N`), validated as
/// any scene file is: the room's solids, the largest circle that clears them, two turns
/// in place. [`SceneError::NoCalibrationCircle`] when no circle fits.
pub fn generated_calibration(seed: u64) -> Result<Scene, SceneError> {
    Scene::from_toml_str(
        &generate_calibration_toml(seed)?,
        &format!("{GENERATED_CIRCLE_PREFIX}{seed}"),
        None,
    )
}

/// The scene file of [`generated_calibration`], for a user to read or edit.
pub fn generate_calibration_toml(seed: u64) -> Result<String, SceneError> {
    let layout = Layout::draw(seed);
    let circle = layout.calibration_circle();
    if circle.radius_m < CALIBRATION_RADIUS_MIN_M {
        return Err(SceneError::NoCalibrationCircle {
            seed,
            largest_m: circle.radius_m.max(0.0),
            least_m: CALIBRATION_RADIUS_MIN_M,
            clearance_m: CLEARANCE_M,
        });
    }
    Ok(layout.to_calibration_toml(seed, &circle))
}

/// The seed a `generated:N` name stands for, if it is one.
pub fn generated_seed(name: &str) -> Option<Result<u64, SceneError>> {
    seed_after(name, GENERATED_PREFIX)
}

/// The seed a `generated-circle:N` name stands for, if it is one.
pub fn generated_circle_seed(name: &str) -> Option<Result<u64, SceneError>> {
    seed_after(name, GENERATED_CIRCLE_PREFIX)
}

fn seed_after(name: &str, prefix: &str) -> Option<Result<u64, SceneError>> {
    let digits = name.strip_prefix(prefix)?;
    Some(digits.parse().map_err(|_| SceneError::GeneratedSeed {
        name: name.to_owned(),
    }))
}

/// A calibration circle: its centre and radius, m (the radius below zero when not even a
/// point keeps the clearance).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Circle {
    center_m: [f64; 2],
    radius_m: f64,
}

/// A furniture box: centre and size, m; height of its top.
#[derive(Debug, Clone, Copy)]
struct Furniture {
    center_m: [f64; 2],
    size_m: [f64; 2],
    height_m: f64,
}

impl Furniture {
    /// Whether the footprint, grown by `margin_m`, overlaps `other`'s.
    fn overlaps(&self, other: &Furniture, margin_m: f64) -> bool {
        (0..2).all(|i| {
            (self.center_m[i] - other.center_m[i]).abs()
                < (self.size_m[i] + other.size_m[i]) / 2.0 + margin_m
        })
    }
}

/// What was drawn for one seed.
#[derive(Debug)]
struct Layout {
    size_m: [f64; 3],
    /// The L-shape's corner block (x and y extent from the north-east corner), if any.
    notch_m: Option<[f64; 2]>,
    /// The loop's corners, counter-clockwise from the start.
    path_m: Vec<[f64; 2]>,
    furniture: Vec<(String, Furniture)>,
}

/// A number rounded to the millimetre, as it is written.
fn mm(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// A size rounded to two millimetres: its half is a whole millimetre, so a box placed by
/// its centre keeps its faces where they were drawn.
fn mm2(x: f64) -> f64 {
    (x * 500.0).round() / 500.0
}

impl Layout {
    fn draw(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut uniform = |lo: f64, hi: f64| mm(rng.random_range(lo..hi));
        let size_m = [
            uniform(4.0, 15.0),
            uniform(3.0, 8.0),
            mm2(uniform(2.3, 3.5)),
        ];
        let [length_m, width_m, height_m] = size_m;

        // Furniture against each wall shifts the loop inwards on that side: the loop keeps
        // CLEARANCE_M from the deepest box there.
        let depth_m = [
            uniform(WALL_BOX_DEPTH_M.0, WALL_BOX_DEPTH_M.1),
            uniform(WALL_BOX_DEPTH_M.0, WALL_BOX_DEPTH_M.1),
        ];
        // Inset of the loop from the x walls (west/east) and the y walls (south/north).
        let inset_m = [mm(depth_m[0] + CLEARANCE_M), mm(depth_m[1] + CLEARANCE_M)];
        let inner_m = [length_m - 2.0 * inset_m[0], width_m - 2.0 * inset_m[1]];

        // The corner block must reach past the loop's straight legs, and leave each of the
        // loop's inner legs at least a metre long.
        let l_shaped = rng.random_bool(0.25);
        let notch_m = [
            mm2(rng.random_range(0.25..0.4) * length_m),
            mm2(rng.random_range(0.25..0.4) * width_m),
        ];
        let notch_fits = (0..2).all(|i| {
            notch_m[i] > inset_m[i] + 0.5 && inner_m[i] - (notch_m[i] - inset_m[i]) >= 1.0
        });
        let notch_m = (l_shaped && notch_fits).then_some(notch_m);

        let (x0, y0) = (inset_m[0], inset_m[1]);
        let (x1, y1) = (length_m - inset_m[0], width_m - inset_m[1]);
        let path_m = match notch_m {
            None => vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
            Some([a, b]) => {
                let xn = mm(length_m - a - CLEARANCE_M);
                let yn = mm(width_m - b - CLEARANCE_M);
                vec![[x0, y0], [x1, y0], [x1, yn], [xn, yn], [xn, y1], [x0, y1]]
            }
        };

        let mut layout = Self {
            size_m,
            notch_m,
            path_m,
            furniture: Vec::new(),
        };
        let count = rng.random_range(0..=6);
        for _ in 0..count {
            // Up to ten tries a box; a box that fits nowhere is left out.
            for _ in 0..10 {
                let candidate = if rng.random_bool(0.7) {
                    layout.wall_box(&mut rng, depth_m)
                } else {
                    layout.free_box(&mut rng)
                };
                if let Some(candidate) = candidate.filter(|c| layout.fits(c, height_m)) {
                    let name = format!("box_{}", layout.furniture.len());
                    layout.furniture.push((name, candidate));
                    break;
                }
            }
        }
        layout
    }

    /// A box against one of the four walls, at most `depth_m` deep.
    fn wall_box(&self, rng: &mut ChaCha8Rng, depth_m: [f64; 2]) -> Option<Furniture> {
        let [length_m, width_m, _] = self.size_m;
        let wall = rng.random_range(0..4);
        let along_m = if wall < 2 { length_m } else { width_m };
        let long_m = mm2(rng.random_range(0.6..(0.4 * along_m).max(0.7)));
        let position_m = mm(rng.random_range(long_m / 2.0..along_m - long_m / 2.0))
            .clamp(long_m / 2.0, along_m - long_m / 2.0);
        let height_m = mm2(rng.random_range(BOX_HEIGHT_M.0..BOX_HEIGHT_M.1));
        // Walls: 0 south (y = 0), 1 north, 2 west (x = 0), 3 east.
        let deep_m = mm2(rng.random_range(0.2..=depth_m[usize::from(wall < 2)]));
        let (center_m, size_m) = match wall {
            0 => ([position_m, deep_m / 2.0], [long_m, deep_m]),
            1 => ([position_m, width_m - deep_m / 2.0], [long_m, deep_m]),
            2 => ([deep_m / 2.0, position_m], [deep_m, long_m]),
            _ => ([length_m - deep_m / 2.0, position_m], [deep_m, long_m]),
        };
        Some(Furniture {
            center_m: center_m.map(mm),
            size_m,
            height_m,
        })
    }

    /// A box free inside the loop, if the loop leaves room for one.
    fn free_box(&self, rng: &mut ChaCha8Rng) -> Option<Furniture> {
        let [x0, y0] = self.path_m[0];
        let [x1, y1] = [self.path_m[1][0], self.path_m[self.path_m.len() - 1][1]];
        let room_m = [x1 - x0 - 2.0 * CLEARANCE_M, y1 - y0 - 2.0 * CLEARANCE_M];
        if room_m[0] < 0.5 || room_m[1] < 0.5 {
            return None;
        }
        let size_m = room_m.map(|r| mm2(rng.random_range(0.3..r.min(3.0))));
        let center_m = [0, 1].map(|i| {
            let lo = [x0, y0][i] + CLEARANCE_M + size_m[i] / 2.0;
            let hi = [x1, y1][i] - CLEARANCE_M - size_m[i] / 2.0;
            mm(if hi > lo {
                rng.random_range(lo..hi)
            } else {
                lo
            })
        });
        Some(Furniture {
            center_m,
            size_m,
            height_m: mm2(rng.random_range(BOX_HEIGHT_M.0..BOX_HEIGHT_M.1)),
        })
    }

    /// Whether a box keeps CLEARANCE_M from the loop, 0.1 m from the other boxes and
    /// out of the corner block, and stands below the ceiling.
    fn fits(&self, candidate: &Furniture, ceiling_m: f64) -> bool {
        if candidate.height_m >= ceiling_m {
            return false;
        }
        if let Some([a, b]) = self.notch_m {
            let block = self.notch_block(a, b);
            if candidate.overlaps(&block, 0.1) {
                return false;
            }
        }
        if self
            .furniture
            .iter()
            .any(|(_, other)| candidate.overlaps(other, 0.1))
        {
            return false;
        }
        let n = self.path_m.len();
        (0..n).all(|i| {
            let (p, q) = (self.path_m[i], self.path_m[(i + 1) % n]);
            distance_to_box(p, q, candidate) >= CLEARANCE_M
        })
    }

    /// Every footprint the robot keeps its clearance from: the furniture and the corner
    /// block.
    fn obstacles(&self) -> Vec<Furniture> {
        let mut boxes: Vec<Furniture> = self.furniture.iter().map(|(_, f)| *f).collect();
        if let Some([a, b]) = self.notch_m {
            boxes.push(self.notch_block(a, b));
        }
        boxes
    }

    /// The largest circle (radius at most [`CALIBRATION_RADIUS_MAX_M`], in whole
    /// millimetres) whose every point keeps [`CLEARANCE_M`] from the walls and every
    /// obstacle, over centres on a 2 cm grid; among the largest, the one nearest the
    /// room's centre.
    ///
    /// A circle of radius r about c clears a footprint (convex) by `CLEARANCE_M` when the
    /// footprint lies outside the annulus r ± `CLEARANCE_M`: its distances from c (from
    /// the nearest point, d_min, to the farthest corner, d_max) are one interval, so
    /// either r ≤ d_min − clearance or r ≥ d_max + clearance.
    fn calibration_circle(&self) -> Circle {
        let [length_m, width_m, _] = self.size_m;
        let obstacles = self.obstacles();
        let middle = [length_m / 2.0, width_m / 2.0];
        let mut best = Circle {
            center_m: middle,
            radius_m: f64::NEG_INFINITY,
        };
        let mut best_offset_m = f64::INFINITY;
        let steps = |extent_m: f64| (extent_m / CIRCLE_SEARCH_STEP_M).floor() as usize;
        for i in 0..=steps(length_m) {
            for j in 0..=steps(width_m) {
                let c = [
                    mm(i as f64 * CIRCLE_SEARCH_STEP_M),
                    mm(j as f64 * CIRCLE_SEARCH_STEP_M),
                ];
                let walls_m = c[0].min(length_m - c[0]).min(c[1]).min(width_m - c[1]);
                let largest = (walls_m - CLEARANCE_M).min(CALIBRATION_RADIUS_MAX_M);
                let radius_m = largest_clearing_radius(c, largest, &obstacles);
                let offset_m = (c[0] - middle[0]).hypot(c[1] - middle[1]);
                if radius_m > best.radius_m
                    || (radius_m == best.radius_m && offset_m < best_offset_m)
                {
                    best = Circle {
                        center_m: c,
                        radius_m,
                    };
                    best_offset_m = offset_m;
                }
            }
        }
        best
    }

    /// The L-shape's corner block as a footprint.
    fn notch_block(&self, a: f64, b: f64) -> Furniture {
        let [length_m, width_m, height_m] = self.size_m;
        Furniture {
            center_m: [length_m - a / 2.0, width_m - b / 2.0],
            size_m: [a, b],
            height_m,
        }
    }

    /// `box` or `L-shaped`.
    fn shape(&self) -> &'static str {
        if self.notch_m.is_some() {
            "L-shaped"
        } else {
            "box"
        }
    }

    fn to_toml(&self, seed: u64) -> String {
        let [length_m, width_m, height_m] = self.size_m;
        let mut text = String::new();
        let shape = self.shape();
        let n = self.path_m.len();
        let loop_m: f64 = (0..n)
            .map(|i| {
                let (p, q) = (self.path_m[i], self.path_m[(i + 1) % n]);
                (q[0] - p[0]).hypot(q[1] - p[1])
            })
            .sum();
        // Writing to a String cannot fail.
        let _ = writeln!(
            text,
            "# A generated room (seed {seed}): {shape}, {length_m} x {width_m} x {height_m} m, \
             {} boxes of furniture.\n# The robot drives one closed counter-clockwise loop of \
             {loop_m:.1} m at {SPEED_MPS} m/s, at least {CLEARANCE_M} m from every wall and \
             obstacle.",
            self.furniture.len(),
        );
        let _ = writeln!(text, "name = \"{GENERATED_PREFIX}{seed}\"");
        let _ = writeln!(
            text,
            "description = \"generated room {seed}: {shape}, {length_m} x {width_m} x \
             {height_m} m, {} boxes; closed loop of {loop_m:.1} m at {SPEED_MPS} m/s\"",
            self.furniture.len()
        );
        self.write_solids(&mut text);
        let [sx, sy] = self.path_m[0];
        let points: Vec<String> = self.path_m[1..]
            .iter()
            .chain(std::iter::once(&self.path_m[0]))
            .map(|[x, y]| format!("[{x:?}, {y:?}]"))
            .collect();
        let _ = writeln!(
            text,
            "\n[robot]\nstart = {{ x_m = {sx:?}, y_m = {sy:?}, yaw_deg = 0.0 }}\nplan = [\n  \
             {{ kind = \"waypoints\", points_m = [{}], speed_mps = {SPEED_MPS}, rate_dps = \
             {TURN_RATE_DPS} }},\n  {{ kind = \"turn\", angle_deg = 90.0, rate_dps = \
             {TURN_RATE_DPS} }},\n]",
            points.join(", ")
        );
        text
    }

    /// The calibration drive's scene file: the room's solids, `circle` from its south
    /// point heading east (the centre to the left), then two turns in place.
    fn to_calibration_toml(&self, seed: u64, circle: &Circle) -> String {
        let [length_m, width_m, height_m] = self.size_m;
        let [cx, cy] = circle.center_m;
        let r = circle.radius_m;
        let shape = self.shape();
        let mut text = String::new();
        let circle_s = std::f64::consts::TAU * r / SPEED_MPS;
        let turns_s = 720.0 / TURN_RATE_DPS;
        let _ = writeln!(
            text,
            "# The calibration drive of generated room {seed} ({GENERATED_PREFIX}{seed}: {shape}, \
             {length_m} x {width_m} x {height_m} m, {} boxes of furniture).\n# One left circle \
             of radius {r} m about ({cx}, {cy}) at {SPEED_MPS} m/s ({circle_s:.0} s), the \
             largest up to {CALIBRATION_RADIUS_MAX_M} m whose every point keeps \
             {CLEARANCE_M} m from the walls and every obstacle,\n# then two turns in place at \
             {TURN_RATE_DPS}°/s ({turns_s:.0} s): the mount's and the odometry's calibration.",
            self.furniture.len(),
        );
        let _ = writeln!(text, "name = \"{GENERATED_CIRCLE_PREFIX}{seed}\"");
        let _ = writeln!(
            text,
            "description = \"calibration drive of generated room {seed}: one circle of radius \
             {r} m at {SPEED_MPS} m/s, two turns in place at the end\""
        );
        self.write_solids(&mut text);
        let _ = writeln!(
            text,
            "\n[robot]\nstart = {{ x_m = {cx:?}, y_m = {:?}, yaw_deg = 0.0 }}\nplan = [\n  \
             {{ kind = \"circle\", radius_m = {r:?}, speed_mps = {SPEED_MPS} }},\n  {{ kind = \
             \"turn\", angle_deg = 720.0, rate_dps = {TURN_RATE_DPS} }},\n]",
            mm(cy - r)
        );
        text
    }

    /// The materials, the room, the corner block and the furniture, as the room's and its
    /// calibration drive's files both write them.
    fn write_solids(&self, text: &mut String) {
        let [length_m, width_m, height_m] = self.size_m;
        let _ = writeln!(
            text,
            "\n[materials]\nplaster = {{ reflectivity = 0.85 }}\nwood = {{ reflectivity = 0.5 }}"
        );
        let _ = writeln!(
            text,
            "\n[room]\nmin_m = [0.0, 0.0, 0.0]\nmax_m = [{length_m:?}, {width_m:?}, \
             {height_m:?}]\nmaterial = \"plaster\""
        );
        if let Some([a, b]) = self.notch_m {
            let block = self.notch_block(a, b);
            let _ = writeln!(
                text,
                "\n# The corner block that makes the floor L-shaped.\n[[box]]\nname = \
                 \"corner_block\"\ncenter_m = [{:?}, {:?}, {:?}]\nsize_m = [{a:?}, {b:?}, \
                 {height_m:?}]\nmaterial = \"plaster\"",
                mm(block.center_m[0]),
                mm(block.center_m[1]),
                mm(height_m / 2.0),
            );
        }
        for (name, f) in &self.furniture {
            let _ = writeln!(
                text,
                "\n[[box]]\nname = \"{name}\"\ncenter_m = [{:?}, {:?}, {:?}]\nsize_m = \
                 [{:?}, {:?}, {:?}]\nmaterial = \"wood\"",
                f.center_m[0],
                f.center_m[1],
                mm(f.height_m / 2.0),
                f.size_m[0],
                f.size_m[1],
                f.height_m,
            );
        }
    }
}

/// A length rounded down to the millimetre.
fn floor_mm(x: f64) -> f64 {
    (x * 1000.0 + 1e-9).floor() / 1000.0
}

/// The largest radius r ≤ `largest_m`, in whole millimetres, of a circle about `c` that
/// clears every one of `obstacles` by [`CLEARANCE_M`] (see
/// [`Layout::calibration_circle`]); −∞ when none does.
fn largest_clearing_radius(c: [f64; 2], largest_m: f64, obstacles: &[Furniture]) -> f64 {
    let spans: Vec<(f64, f64)> = obstacles
        .iter()
        .map(|b| {
            let near = [0, 1].map(|i| ((c[i] - b.center_m[i]).abs() - b.size_m[i] / 2.0).max(0.0));
            let far = [0, 1].map(|i| (c[i] - b.center_m[i]).abs() + b.size_m[i] / 2.0);
            (near[0].hypot(near[1]), far[0].hypot(far[1]))
        })
        .collect();
    let clears = |r: f64| {
        spans
            .iter()
            .all(|&(near, far)| r <= near - CLEARANCE_M || r >= far + CLEARANCE_M)
    };
    // The largest feasible radius is `largest_m` or an obstacle's nearest distance less
    // the clearance, whichever is the largest that clears them all.
    // Each in whole millimetres, checked as written.
    let mut candidates: Vec<f64> = std::iter::once(largest_m)
        .chain(spans.iter().map(|&(near, _)| near - CLEARANCE_M))
        .filter(|&r| r <= largest_m)
        .map(floor_mm)
        .collect();
    candidates.sort_by(|a, b| b.total_cmp(a));
    candidates
        .into_iter()
        .find(|&r| clears(r))
        .unwrap_or(f64::NEG_INFINITY)
}

/// Distance from the segment p–q to the box's footprint (0 when they touch).
fn distance_to_box(p: [f64; 2], q: [f64; 2], b: &Furniture) -> f64 {
    let half = [b.size_m[0] / 2.0, b.size_m[1] / 2.0];
    let to_box = |s: [f64; 2]| {
        let d = [0, 1].map(|i| ((s[i] - b.center_m[i]).abs() - half[i]).max(0.0));
        d[0].hypot(d[1])
    };
    // The loop's legs are axis-aligned: sample them densely enough for a millimetre.
    let length_m = (q[0] - p[0]).hypot(q[1] - p[1]);
    let steps = (length_m / 0.005).ceil().max(1.0) as usize;
    (0..=steps)
        .map(|k| {
            let t = k as f64 / steps as f64;
            to_box([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])])
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlanSegment;

    #[test]
    fn every_seed_of_a_range_gives_a_valid_scene_inside_the_stated_bounds() {
        for seed in 0..60 {
            let scene = generated(seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            let [x, y, z] = scene.room.max_m;
            assert!((4.0..=15.0).contains(&x), "seed {seed}: length {x}");
            assert!((3.0..=8.0).contains(&y), "seed {seed}: width {y}");
            assert!((2.3..=3.5).contains(&z), "seed {seed}: height {z}");
            let furniture = scene
                .boxes
                .iter()
                .filter(|b| b.name != "corner_block")
                .count();
            assert!(furniture <= 6, "seed {seed}: {furniture} boxes");
        }
    }

    #[test]
    fn the_loop_keeps_its_clearance_from_walls_and_boxes_and_closes() {
        for seed in 0..60 {
            let layout = Layout::draw(seed);
            let [length_m, width_m, _] = layout.size_m;
            for p in &layout.path_m {
                let wall_m = p[0].min(p[1]).min(length_m - p[0]).min(width_m - p[1]);
                assert!(
                    wall_m >= CLEARANCE_M - 1e-9,
                    "seed {seed}: {p:?} near a wall"
                );
            }
            let n = layout.path_m.len();
            let mut boxes: Vec<Furniture> = layout.furniture.iter().map(|(_, f)| *f).collect();
            if let Some([a, b]) = layout.notch_m {
                boxes.push(layout.notch_block(a, b));
            }
            for b in &boxes {
                for i in 0..n {
                    let (p, q) = (layout.path_m[i], layout.path_m[(i + 1) % n]);
                    let d = distance_to_box(p, q, b);
                    assert!(
                        d >= CLEARANCE_M - 1e-9,
                        "seed {seed}: leg {i} {d:.3} m from {b:?}"
                    );
                }
            }
            let scene = generated(seed).unwrap();
            let trajectory = scene.robot.trajectory();
            let end = trajectory.pose_at(trajectory.duration_s());
            let start = scene.robot.start;
            assert!((end.x_m - start.x_m).abs() < 1e-9, "seed {seed}");
            assert!((end.y_m - start.y_m).abs() < 1e-9, "seed {seed}");
            let yaw_error = (end.yaw_rad - start.yaw_deg.to_radians()).sin().abs();
            assert!(yaw_error < 1e-9, "seed {seed}: ends turned by {yaw_error}");
        }
    }

    #[test]
    fn a_seed_always_gives_the_same_text_and_the_seeds_differ() {
        assert_eq!(generate_toml(3), generate_toml(3));
        assert_ne!(generate_toml(3), generate_toml(4));
        let shapes: Vec<bool> = (0..40).map(|s| Layout::draw(s).notch_m.is_some()).collect();
        assert!(shapes.iter().any(|&l| l) && shapes.iter().any(|&l| !l));
    }

    #[test]
    fn the_written_text_loads_back_as_the_same_scene() {
        let text = generate_toml(11);
        let scene = Scene::from_toml_str(&text, "room.toml", None).unwrap();
        assert_eq!(scene, generated(11).unwrap());
    }

    /// The least distance from the circle about `c` of radius `r` to the walls and
    /// `obstacles`, sampled every 5 mm along it (within 2.5 mm of the exact least
    /// distance: a distance is 1-Lipschitz along the circle).
    fn sampled_clearance(layout: &Layout, c: [f64; 2], r: f64, obstacles: &[Furniture]) -> f64 {
        let [length_m, width_m, _] = layout.size_m;
        let samples = (std::f64::consts::TAU * r / 0.005).ceil().max(8.0) as usize;
        (0..samples)
            .map(|k| {
                let (sin, cos) = (std::f64::consts::TAU * k as f64 / samples as f64).sin_cos();
                let p = [c[0] + r * cos, c[1] + r * sin];
                let walls = p[0].min(length_m - p[0]).min(p[1]).min(width_m - p[1]);
                obstacles
                    .iter()
                    .map(|b| distance_to_box(p, p, b))
                    .fold(walls, f64::min)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_calibration_circle_keeps_its_clearance_and_loads_with_the_rooms_solids() {
        let mut drives = 0;
        for seed in 0..60 {
            let layout = Layout::draw(seed);
            let circle = layout.calibration_circle();
            let obstacles = layout.obstacles();
            match generated_calibration(seed) {
                Ok(scene) => {
                    drives += 1;
                    let r = circle.radius_m;
                    assert!(
                        (CALIBRATION_RADIUS_MIN_M..=CALIBRATION_RADIUS_MAX_M).contains(&r),
                        "seed {seed}: radius {r}"
                    );
                    let clearance = sampled_clearance(&layout, circle.center_m, r, &obstacles);
                    assert!(
                        clearance >= CLEARANCE_M - 1e-9,
                        "seed {seed}: {circle:?} passes {clearance:.4} m from an obstacle"
                    );
                    let room = generated(seed).unwrap();
                    assert_eq!(scene.room, room.room, "seed {seed}");
                    assert_eq!(scene.boxes, room.boxes, "seed {seed}");
                    assert_eq!(scene.materials, room.materials, "seed {seed}");
                    assert!(
                        matches!(
                            scene.robot.plan[..],
                            [PlanSegment::Circle { radius_m, .. }, PlanSegment::Turn { angle_deg, .. }]
                                if radius_m == r && angle_deg == 720.0
                        ),
                        "seed {seed}: {:?}",
                        scene.robot.plan
                    );
                    // The robot drives the circle about its centre and ends where it began.
                    let trajectory = scene.robot.trajectory();
                    let half = trajectory.pose_at(std::f64::consts::PI * r / SPEED_MPS);
                    let top = [circle.center_m[0], circle.center_m[1] + r];
                    assert!(
                        (half.x_m - top[0]).hypot(half.y_m - top[1]) < 1e-6,
                        "seed {seed}: half-way at ({}, {}), not {top:?}",
                        half.x_m,
                        half.y_m
                    );
                    let end = trajectory.pose_at(trajectory.duration_s());
                    let start = scene.robot.start;
                    assert!((end.x_m - start.x_m).hypot(end.y_m - start.y_m) < 1e-6);
                }
                Err(SceneError::NoCalibrationCircle { largest_m, .. }) => {
                    assert!(largest_m < CALIBRATION_RADIUS_MIN_M, "seed {seed}");
                }
                Err(other) => panic!("seed {seed}: {other}"),
            }
        }
        assert!(
            drives >= 50,
            "{drives} of 60 rooms have a calibration drive"
        );
    }

    #[test]
    fn no_larger_calibration_circle_keeps_the_clearance() {
        // On a coarser grid of centres, checked by sampling: a circle 2 cm larger than
        // the one chosen passes closer than the clearance wherever it is centred (the
        // sampling misses at most 2.5 mm of an approach).
        for seed in [0, 1, 2] {
            let layout = Layout::draw(seed);
            let circle = layout.calibration_circle();
            if circle.radius_m >= CALIBRATION_RADIUS_MAX_M {
                continue;
            }
            let r = circle.radius_m + 0.02;
            let obstacles = layout.obstacles();
            let [length_m, width_m, _] = layout.size_m;
            for i in 0..(length_m / 0.2) as usize {
                for j in 0..(width_m / 0.2) as usize {
                    let c = [0.1 + 0.2 * i as f64, 0.1 + 0.2 * j as f64];
                    let clearance = sampled_clearance(&layout, c, r, &obstacles);
                    assert!(
                        clearance < CLEARANCE_M,
                        "seed {seed}: radius {r} about {c:?} clears by {clearance:.3} m"
                    );
                }
            }
        }
    }

    #[test]
    fn calibration_drives_resolve_by_name() {
        let scene = Scene::resolve("generated-circle:5").unwrap();
        assert_eq!(scene.name, "generated-circle:5");
        assert!(generated_circle_seed("generated:5").is_none());
        assert!(
            generated_circle_seed("generated-circle:x")
                .unwrap()
                .is_err()
        );
        let text = generate_calibration_toml(5).unwrap();
        assert_eq!(
            Scene::from_toml_str(&text, "circle.toml", None).unwrap(),
            generated_calibration(5).unwrap()
        );
    }

    #[test]
    fn a_name_that_is_not_a_seed_is_refused() {
        assert!(generated_seed("lab").is_none());
        assert_eq!(generated_seed("generated:42").unwrap().unwrap(), 42);
        let error = generated_seed("generated:x").unwrap().unwrap_err();
        assert!(error.to_string().contains("generated:x"), "{error}");
    }
}
