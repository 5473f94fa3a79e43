//! [`measure_room`]: the paper's measurement (Table 3): filter, fit the planes, pair
//! opposite ones and measure the room's dimensions with their spread.

use serde::{Deserialize, Serialize};

use crate::truth::{TruthDimension, TruthPlane};

use super::error::require_positive;
use super::{
    ExtractionConfig, OutlierConfig, PairDistance, PlaneClass, PlaneError, PlaneFit, PointSet,
    RansacConfig, Spread, extract_planes, match_truth_planes, opposite_pairs, pair_distance,
    remove_statistical_outliers, voxel_downsample,
};

/// Settings of [`measure_room`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasureConfig {
    /// Voxel downsampling first (`None`: off), m.
    pub voxel_m: Option<f64>,
    /// Statistical outlier removal next (`None`: off).
    pub outliers: Option<OutlierConfig>,
    /// Sequential RANSAC.
    pub extraction: ExtractionConfig,
    /// Horizontal / vertical within this angle ([`PlaneClass::of`]), rad.
    pub class_tolerance_rad: f64,
    /// Opposite planes are antiparallel within this angle ([`opposite_pairs`]), rad.
    pub parallel_tolerance_rad: f64,
    /// A fitted plane is a truth plane when the normals agree within this, rad …
    pub truth_normal_tolerance_rad: f64,
    /// … and its inliers' centroid is within this of the truth plane, m.
    pub truth_offset_tolerance_m: f64,
}

impl Default for MeasureConfig {
    /// 2 cm voxels; outliers beyond 2 σ of the mean distance to 20 neighbours; RANSAC
    /// with a 5 cm threshold (the X4's range noise is about 1 % of range, 3–5 cm at the
    /// walls of a lab; a 2 cm band would cut each wall into several parallel slabs),
    /// adaptive at confidence 0.999 capped at 5000, three refits, seed 0; planes of at
    /// least 500 points, at most 20; 10° for the classes, the pairing and the truth
    /// normals; 0.25 m for the truth offsets.
    fn default() -> Self {
        let ten_degrees = 10.0_f64.to_radians();
        Self {
            voxel_m: Some(0.02),
            outliers: Some(OutlierConfig::default()),
            extraction: ExtractionConfig {
                ransac: RansacConfig {
                    threshold_m: 0.05,
                    ..RansacConfig::default()
                },
                min_inliers: 500,
                max_planes: 20,
            },
            class_tolerance_rad: ten_degrees,
            parallel_tolerance_rad: ten_degrees,
            truth_normal_tolerance_rad: ten_degrees,
            truth_offset_tolerance_m: 0.25,
        }
    }
}

impl MeasureConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), PlaneError> {
        if let Some(voxel_m) = self.voxel_m {
            require_positive("voxel_m", voxel_m)?;
        }
        if let Some(outliers) = &self.outliers {
            outliers.validate()?;
        }
        self.extraction.validate()?;
        for (name, value) in [
            ("class_tolerance_rad", self.class_tolerance_rad),
            ("parallel_tolerance_rad", self.parallel_tolerance_rad),
            (
                "truth_normal_tolerance_rad",
                self.truth_normal_tolerance_rad,
            ),
        ] {
            if !(value > 0.0 && value < std::f64::consts::FRAC_PI_4) {
                return Err(PlaneError::InvalidSetting {
                    name,
                    value,
                    expected: "an angle in (0, π/4) rad",
                });
            }
        }
        require_positive("truth_offset_tolerance_m", self.truth_offset_tolerance_m)
    }
}

/// The scene's named planes and dimensions (from `truth.json`), to name and score the
/// measurement.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RoomTruth {
    /// Named planes.
    pub planes: Vec<TruthPlane>,
    /// Named dimensions between them.
    pub dimensions: Vec<TruthDimension>,
}

/// A fitted plane as reported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredPlane {
    /// The truth name if matched, else `plane_<k>` with `k` the extraction order.
    pub name: String,
    /// Unit normal, toward the centroid of the filtered cloud.
    pub normal: [f64; 3],
    /// `normal · p = offset_m` on the plane, m.
    pub offset_m: f64,
    /// Inlier count.
    pub inliers: usize,
    /// Root-mean-square distance of the inliers, m.
    pub rms_m: f64,
    /// Orientation class.
    pub class: PlaneClass,
    /// The truth plane it was matched to, if truth was given and one matched.
    pub truth_name: Option<String>,
}

/// A measured distance between two opposite planes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredDimension {
    /// `L1`, `L2`, `L3` (or the truth's name).
    pub name: String,
    /// The two planes, by [`MeasuredPlane::name`].
    pub planes: [String; 2],
    /// The pooled median distance ([`PairDistance`]), m.
    pub distance_m: f64,
    /// Its boxplot, both directions pooled, m.
    pub spread: Spread,
    /// Distances of the first plane's inliers to the second plane, m.
    pub first_to_second: Spread,
    /// Distances of the second plane's inliers to the first plane, m.
    pub second_to_first: Spread,
    /// The truth's distance, m (with truth).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub truth_m: Option<f64>,
    /// `distance_m − truth_m`, m (with truth).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub error_m: Option<f64>,
}

/// How many points each step kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointCounts {
    /// Points in.
    pub input: usize,
    /// After voxel downsampling.
    pub after_voxel: usize,
    /// After outlier removal: the points RANSAC searched.
    pub after_outliers: usize,
    /// Inliers of some plane.
    pub in_planes: usize,
}

/// The result of [`measure_room`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Points through the steps.
    pub points: PointCounts,
    /// Every fitted plane, in extraction order (largest first), small ones included.
    pub planes: Vec<MeasuredPlane>,
    /// The room's dimensions found.
    pub dimensions: Vec<MeasuredDimension>,
    /// Truth dimensions whose two planes were not both found.
    pub missing_dimensions: Vec<String>,
    /// The floor's tilt: the upward-facing plane of `L3` (when measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor: Option<FloorTilt>,
}

/// How far the floor is out of level in the cloud's frame (the world's, z up: against
/// gravity when the poses carry the IMU's attitude).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloorTilt {
    /// The plane, by [`MeasuredPlane::name`].
    pub plane: String,
    /// Angle of its normal from the vertical, rad.
    pub tilt_rad: f64,
    /// Its rise per metre toward +x and +y (`dz/dx`, `dz/dy`).
    pub gradient: [f64; 2],
}

impl FloorTilt {
    /// The tilt of `plane` if its normal faces up (z > 0).
    fn of(plane: &MeasuredPlane) -> Option<Self> {
        let [nx, ny, nz] = plane.normal;
        (nz > 0.0).then(|| Self {
            plane: plane.name.clone(),
            tilt_rad: nx.hypot(ny).atan2(nz),
            gradient: [-nx / nz, -ny / nz],
        })
    }
}

/// Measures a room: voxel downsampling and statistical outlier removal (if configured),
/// sequential RANSAC ([`extract_planes`]), classes ([`PlaneClass::of`]), then the
/// dimensions, each a [`PairDistance`]:
///
/// - **with truth**: fitted planes take the names of the scene planes they match
///   ([`match_truth_planes`]), and each truth dimension (e.g. `L1` between `wall_x_min`
///   and `wall_x_max`) is measured between the fitted planes matched to its two planes,
///   with `truth_m` and `error_m`; a truth dimension without both planes is listed in
///   `missing_dimensions`;
/// - **over a floor out of level**: the pairs' distances are pooled medians of point
///   to plane distances, so `L3` between a tilted floor and a level ceiling is the
///   height along the plumb walls at the middle of the floor's points, and `floor`
///   gives the floor's tilt and gradient;
/// - **without truth**: pairs by axis from the opposite pairs ([`opposite_pairs`]),
///   largest first (ranked by the smaller inlier count of the two planes): the largest
///   horizontal pair is `L3`; the largest vertical pair and the largest vertical pair
///   perpendicular to it (within the class tolerance) are `L1` and `L2`, `L1` the longer
///   (the room's long side first). Smaller pairs (worktops against the ceiling,
///   duplicates of a noisy wall) are not dimensions.
///
/// Errors: those of the steps ([`PlaneError`]).
pub fn measure_room(
    set: &PointSet,
    config: &MeasureConfig,
    truth: Option<&RoomTruth>,
) -> Result<Measurement, PlaneError> {
    config.validate()?;
    let input = set.len();
    let voxelised = match config.voxel_m {
        Some(voxel_m) => voxel_downsample(set, voxel_m)?,
        None => set.clone(),
    };
    let after_voxel = voxelised.len();
    let filtered = match &config.outliers {
        Some(outliers) => {
            let removal = remove_statistical_outliers(&voxelised, outliers)?;
            voxelised.subset(&removal.kept)
        }
        None => voxelised,
    };
    let fits = extract_planes(&filtered, &config.extraction)?;
    let classes: Vec<PlaneClass> = fits
        .iter()
        .map(|f| PlaneClass::of(&f.plane, config.class_tolerance_rad))
        .collect();
    let matched = match truth {
        Some(truth) => match_truth_planes(
            &fits,
            &truth.planes,
            config.truth_normal_tolerance_rad,
            config.truth_offset_tolerance_m,
        ),
        None => vec![None; fits.len()],
    };
    let planes: Vec<MeasuredPlane> = fits
        .iter()
        .enumerate()
        .map(|(k, fit)| {
            let truth_name =
                matched[k].and_then(|t| truth.map(|truth| truth.planes[t].name.clone()));
            MeasuredPlane {
                name: truth_name.clone().unwrap_or_else(|| format!("plane_{k}")),
                normal: fit.plane.normal,
                offset_m: fit.plane.offset_m,
                inliers: fit.inliers.len(),
                rms_m: fit.rms_m,
                class: classes[k],
                truth_name,
            }
        })
        .collect();
    let measure = |name: String, [a, b]: [usize; 2], truth_m: Option<f64>| {
        let distance = pair_distance(&filtered, &fits[a], &fits[b])?;
        Some(dimension(
            name,
            [&planes[a], &planes[b]],
            &distance,
            truth_m,
        ))
    };
    let mut dimensions = Vec::new();
    let mut missing_dimensions = Vec::new();
    match truth {
        Some(truth) => {
            for wanted in &truth.dimensions {
                let find = |plane: &str| {
                    (0..fits.len()).find(|&k| planes[k].truth_name.as_deref() == Some(plane))
                };
                let found = match (find(&wanted.planes[0]), find(&wanted.planes[1])) {
                    (Some(a), Some(b)) if a != b => {
                        measure(wanted.name.clone(), [a, b], Some(wanted.distance_m))
                    }
                    _ => None,
                };
                match found {
                    Some(d) => dimensions.push(d),
                    None => missing_dimensions.push(wanted.name.clone()),
                }
            }
        }
        None => {
            for (name, pair) in axis_pairs(&fits, &classes, &filtered, config) {
                dimensions.extend(measure(name.to_owned(), pair, None));
            }
        }
    }
    let floor = dimensions.iter().find(|d| d.name == "L3").and_then(|d| {
        d.planes
            .iter()
            .filter_map(|name| planes.iter().find(|p| &p.name == name))
            .find_map(FloorTilt::of)
    });
    Ok(Measurement {
        floor,
        points: PointCounts {
            input,
            after_voxel,
            after_outliers: filtered.len(),
            in_planes: fits.iter().map(|f| f.inliers.len()).sum(),
        },
        planes,
        dimensions,
        missing_dimensions,
    })
}

fn dimension(
    name: String,
    [a, b]: [&MeasuredPlane; 2],
    distance: &PairDistance,
    truth_m: Option<f64>,
) -> MeasuredDimension {
    MeasuredDimension {
        name,
        planes: [a.name.clone(), b.name.clone()],
        distance_m: distance.distance_m,
        spread: distance.spread,
        first_to_second: distance.first_to_second,
        second_to_first: distance.second_to_first,
        truth_m,
        error_m: truth_m.map(|t| distance.distance_m - t),
    }
}

/// Without truth: `L3` the largest horizontal pair, `L1`/`L2` the largest two
/// perpendicular vertical pairs, longer first.
fn axis_pairs(
    fits: &[PlaneFit],
    classes: &[PlaneClass],
    set: &PointSet,
    config: &MeasureConfig,
) -> Vec<(&'static str, [usize; 2])> {
    let mut pairs = opposite_pairs(fits, set.centroid_m(), config.parallel_tolerance_rad);
    let size = |[a, b]: [usize; 2]| {
        let (na, nb) = (fits[a].inliers.len(), fits[b].inliers.len());
        (na.min(nb), na + nb)
    };
    pairs.sort_by(|p, q| size(*q).cmp(&size(*p)).then(p.cmp(q)));
    let of_class = |class: PlaneClass| {
        pairs
            .iter()
            .copied()
            .filter(move |&[a, b]| classes[a] == class && classes[b] == class)
    };
    let mut named = Vec::new();
    if let Some(floor_ceiling) = of_class(PlaneClass::Horizontal).next() {
        named.push(("L3", floor_ceiling));
    }
    let mut vertical = of_class(PlaneClass::Vertical);
    if let Some(first) = vertical.next() {
        let normal = fits[first[0]].plane.normal;
        let perpendicular = vertical.find(|&[a, _]| {
            let n = fits[a].plane.normal;
            let cos = (normal[0] * n[0] + normal[1] * n[1] + normal[2] * n[2]).abs();
            cos <= config.class_tolerance_rad.sin()
        });
        match perpendicular {
            Some(second) => {
                let length = |pair: [usize; 2]| {
                    pair_distance(set, &fits[pair[0]], &fits[pair[1]]).map_or(0.0, |d| d.distance_m)
                };
                let (long, short) = if length(second) > length(first) {
                    (second, first)
                } else {
                    (first, second)
                };
                named.splice(0..0, [("L1", long), ("L2", short)]);
            }
            None => named.insert(0, ("L1", first)),
        }
    }
    named
}
